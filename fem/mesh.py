r"""Structured, graded triangle meshes of the rectangle [0, L] x [0, H].

The top surface y = H is the interesting one (wrinkles, contact), so elements are finest there
and grow geometrically with depth; an optional contact zone x in [x0, x1] is refined in x and
the spacing grows geometrically away from it. A film layer of thickness ``h`` at the top gets
uniform rows, at least two through its thickness, and its elements carry the subdomain tag
``"film"`` (the rest ``"substrate"``).

The mesh is built row by row from the top. A row is a band y in [y_{r+1}, y_r] between two
horizontal lines of nodes. Where the row is tall compared with the x spacing, neighbouring
x intervals are merged in pairs by a conforming transition (three triangles over one bottom
interval and two top intervals)::

    t0----t1----t2          regular interval:  t0----t1
    | \   |   / |                              |  /  |
    |  \  |  /  |                              | /   |
    b0-------- b1                              b0----b1

so the mesh is coarse in both directions deep down. Every row has nodes at x = 0 and x = L at
the same heights, so left and right boundary nodes match one to one (periodic in x is done by
tying those degrees of freedom, see :mod:`fem.constraints`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from skfem import MeshTri

__all__ = ["BodyMesh", "graded_rectangle", "rectangle", "MATERIAL_NAMES"]

MATERIAL_NAMES = ("substrate", "film")   # material id 0, 1
_MAX_ELEMENTS = 20_000_000


@dataclass
class BodyMesh:
    """A rectangle mesh with its geometry and tags.

    ``mesh`` is a scikit-fem MeshTri with boundaries ``top``, ``bottom``, ``left``, ``right``
    and subdomains ``substrate`` (and ``film``); ``material_id[e]`` is 0 (substrate) or 1 (film);
    ``periodic`` says the mesh is meant to be periodic in x (its x = 0 and x = L nodes match).
    """

    mesh: MeshTri
    L: float
    H: float
    film_thickness: float
    material_id: np.ndarray
    periodic: bool = False

    @property
    def n_elements(self):
        return self.mesh.t.shape[1]

    def min_film_layers(self):
        """Fewest elements crossed by a vertical line through the film (0 without film)."""
        if self.film_thickness <= 0:
            return 0
        y = self.mesh.p[1]
        levels = np.unique(np.round(y[y >= self.H - self.film_thickness - 1e-12 * self.H], 12))
        return len(levels) - 1


def _positive(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number (allowed: 0 < {name} < inf), got {value!r}")
    return value


def _graded_sizes(length, h_start, h_max, growth):
    """Interval sizes starting at h_start, growing by `growth` per interval up to h_max, that
    add up to `length` exactly (all sizes rescaled by one common factor)."""
    sizes, total = [], 0.0
    h = h_start
    while total < length * (1 - 1e-12):
        sizes.append(h)
        total += h
        h = min(h * growth, h_max)
    sizes = np.array(sizes)
    if len(sizes) > 1 and total - length > 0.5 * sizes[-1]:
        sizes = sizes[:-1]    # dropping the overshooting last one distorts less than keeping it
    return sizes * (length / sizes.sum())


def _x_nodes(L, surface_size, contact_zone, contact_size, growth):
    if contact_zone is None:
        n = max(1, math.ceil(L / surface_size - 1e-9))
        return np.linspace(0.0, L, n + 1)
    x0, x1 = contact_zone
    n_mid = max(1, math.ceil((x1 - x0) / contact_size - 1e-9))
    mid = np.linspace(x0, x1, n_mid + 1)
    left = x0 - np.cumsum(_graded_sizes(x0, contact_size, surface_size, growth))[::-1] if x0 > 0 else np.array([])
    right = x1 + np.cumsum(_graded_sizes(L - x1, contact_size, surface_size, growth)) if x1 < L else np.array([])
    xs = np.concatenate([left, mid, right])
    xs[0], xs[-1] = 0.0, L
    return xs


def _y_levels(H, h_top, bulk_size, growth, film_thickness, film_layers):
    """Node heights from the top (y = H) down to 0."""
    levels = [H]
    depth_left = H
    if film_thickness > 0:
        n_f = max(film_layers, math.ceil(film_thickness / h_top - 1e-9))
        levels += list(H - film_thickness * np.arange(1, n_f + 1) / n_f)
        depth_left = H - film_thickness
        h_top = film_thickness / n_f
    sizes = _graded_sizes(depth_left, h_top, max(bulk_size, h_top), growth)
    levels += list(depth_left - np.cumsum(sizes))
    levels = np.array(levels)
    levels[-1] = 0.0
    return levels


def _build(L, H, xs_top, y_levels, coarsen, bulk_size, no_coarsen_above):
    rows_x = [xs_top]
    tris = []
    offsets = [0]
    for r in range(len(y_levels) - 1):
        xs = rows_x[-1]
        dy = y_levels[r] - y_levels[r + 1]
        top_ids = offsets[-1] + np.arange(len(xs))
        keep = np.ones(len(xs), dtype=bool)
        merge_at = []                       # index k of the left interval of a merged pair
        if coarsen and y_levels[r + 1] < no_coarsen_above:
            dx = np.diff(xs)
            k = 0
            while k < len(dx) - 1:
                w = dx[k] + dx[k + 1]
                if w <= 2.0 * dy and w <= bulk_size * (1 + 1e-9):
                    merge_at.append(k)
                    keep[k + 1] = False
                    k += 2
                else:
                    k += 1
        xs_bot = xs[keep]
        bot_offset = offsets[-1] + len(xs)
        bot_index = np.full(len(xs), -1)
        bot_index[keep] = bot_offset + np.arange(len(xs_bot))
        merged = set(merge_at)
        k = 0
        while k < len(xs) - 1:
            if k in merged:
                b0, b1 = bot_index[k], bot_index[k + 2]
                t0, t1, t2 = top_ids[k], top_ids[k + 1], top_ids[k + 2]
                tris += [(b0, t1, t0), (b0, b1, t1), (b1, t2, t1)]
                k += 2
            else:
                bl, br = bot_index[k], bot_index[k + 1]
                tl, tr = top_ids[k], top_ids[k + 1]
                tris += [(bl, br, tr), (bl, tr, tl)]
                k += 1
        rows_x.append(xs_bot)
        offsets.append(bot_offset)
    p = np.concatenate([np.vstack([xs, np.full(len(xs), y)]) for xs, y in zip(rows_x, y_levels)], axis=1)
    t = np.array(tris, dtype=np.int64).T
    return p, t


def _finish(p, t, L, H, film_thickness, periodic):
    mesh = MeshTri(np.ascontiguousarray(p), np.ascontiguousarray(t), sort_t=False)
    centroid_y = p[1, t].mean(axis=0)
    material_id = np.zeros(t.shape[1], dtype=np.int64)
    if film_thickness > 0:
        material_id[centroid_y > H - film_thickness] = 1
    subdomains = {"substrate": np.nonzero(material_id == 0)[0]}
    if film_thickness > 0:
        subdomains["film"] = np.nonzero(material_id == 1)[0]
    tol = 1e-9 * max(L, H)
    mesh = mesh.with_boundaries({
        "top": lambda x: np.abs(x[1] - H) < tol,
        "bottom": lambda x: np.abs(x[1]) < tol,
        "left": lambda x: np.abs(x[0]) < tol,
        "right": lambda x: np.abs(x[0] - L) < tol,
    }).with_subdomains(subdomains)
    return BodyMesh(mesh=mesh, L=L, H=H, film_thickness=film_thickness,
                    material_id=material_id, periodic=bool(periodic))


def _check_film(H, film_thickness, film_layers):
    if film_thickness is None or film_thickness == 0:
        return 0.0
    h = _positive("film_thickness", film_thickness)
    if h >= H:
        raise ValueError(f"film thicker than the body: film_thickness={h} must be < H={H}")
    if int(film_layers) != film_layers or film_layers < 2:
        raise ValueError(f"film_layers must be an integer >= 2 (elements through the film), got {film_layers!r}")
    return h


def graded_rectangle(L, H, *, surface_size, bulk_size=None, film_thickness=None, film_layers=2,
                     contact_zone=None, contact_size=None, growth=1.2, coarsen=True, periodic=False):
    """Graded triangle mesh of [0, L] x [0, H] (see the module docstring).

    surface_size  element size at the top surface (first row height, x spacing away from a
                  contact zone); 0 < surface_size <= min(L, H)
    bulk_size     largest element size deep down, >= surface_size (default: H / 4)
    film_thickness, film_layers
                  a film of thickness 0 < h < H on top with >= film_layers >= 2 uniform rows
    contact_zone  (x0, x1) with 0 <= x0 < x1 <= L, meshed with x spacing contact_size
                  (default surface_size/4), growing by `growth` away from it
    growth        size ratio of neighbouring rows/columns, 1 <= growth <= 3
    coarsen       merge x intervals in pairs with depth (False: a tensor-product grid)
    periodic      mark the mesh as periodic in x (nodes at x = 0 and L match by construction)
    """
    L, H = _positive("L", L), _positive("H", H)
    surface_size = _positive("surface_size", surface_size)
    if surface_size > min(L, H):
        raise ValueError(f"surface_size={surface_size} must be <= min(L, H) = {min(L, H)} "
                         "(allowed: 0 < surface_size <= min(L, H))")
    bulk_size = max(H / 4, surface_size) if bulk_size is None else _positive("bulk_size", bulk_size)
    if bulk_size < surface_size:
        raise ValueError(f"bulk_size={bulk_size} must be >= surface_size={surface_size}")
    if not (1.0 <= float(growth) <= 3.0):
        raise ValueError(f"growth must be in [1, 3], got {growth!r}")
    h = _check_film(H, film_thickness, film_layers)
    h_top = surface_size
    h_x = surface_size if contact_zone is None else (surface_size / 4 if contact_size is None else contact_size)
    try:
        h_x = float(h_x)
    except (TypeError, ValueError):
        h_x = surface_size
    if h_x > 0 and 2 * L / h_x > _MAX_ELEMENTS:
        raise ValueError(f"mesh sizes give over {2 * L / h_x:.3g} elements in the top row alone "
                         f"(allowed <= {_MAX_ELEMENTS}); increase surface_size/contact_size")
    if contact_zone is not None:
        x0, x1 = map(float, contact_zone)
        if not (0.0 <= x0 < x1 <= L):
            raise ValueError(f"contact_zone=(x0, x1) needs 0 <= x0 < x1 <= L={L}, got {contact_zone!r}")
        contact_size = surface_size / 4 if contact_size is None else _positive("contact_size", contact_size)
        if contact_size > surface_size:
            raise ValueError(f"contact_size={contact_size} must be <= surface_size={surface_size}")
        h_top = contact_size
        xs = _x_nodes(L, surface_size, (x0, x1), contact_size, float(growth))
    else:
        xs = _x_nodes(L, surface_size, None, None, float(growth))
    estimate = 2 * len(xs) * (1 + H / h_top)
    if not coarsen and estimate > _MAX_ELEMENTS:
        raise ValueError(f"mesh sizes give about {estimate:.3g} elements (allowed <= {_MAX_ELEMENTS}); "
                         "increase surface_size/contact_size or enable coarsen")
    ys = _y_levels(H, h_top, bulk_size, float(growth), h, int(film_layers))
    p, t = _build(L, H, xs, ys, coarsen, bulk_size, no_coarsen_above=H - h - 1e-12 * H)
    if t.shape[1] > _MAX_ELEMENTS:
        raise ValueError(f"mesh has {t.shape[1]} elements (allowed <= {_MAX_ELEMENTS}); coarsen it")
    return _finish(p, t, L, H, h, periodic)


def rectangle(L, H, nx, ny, *, film_thickness=None, periodic=False):
    """Uniform nx x ny grid of [0, L] x [0, H], each cell cut along its (bottom-left, top-right)
    diagonal; refining nx, ny by 2 gives nested meshes. With a film, the film boundary
    y = H - h must lie on a grid line and be at least two rows thick."""
    L, H = _positive("L", L), _positive("H", H)
    for name, n in (("nx", nx), ("ny", ny)):
        if int(n) != n or n < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {n!r}")
    if nx * ny * 2 > _MAX_ELEMENTS:
        raise ValueError(f"nx*ny*2 = {2 * nx * ny} elements (allowed <= {_MAX_ELEMENTS})")
    h = _check_film(H, film_thickness, 2)
    ys = np.linspace(H, 0.0, int(ny) + 1)
    if h > 0:
        rows_in_film = np.sum(ys > H - h + 1e-9 * H)
        if not np.any(np.isclose(ys, H - h)) or rows_in_film < 2:
            raise ValueError(f"film_thickness={h} must be a multiple of H/ny={H / ny} and at least 2 rows")
    p, t = _build(L, H, np.linspace(0.0, L, int(nx) + 1), ys, False, np.inf, -np.inf)
    return _finish(p, t, L, H, h, periodic)
