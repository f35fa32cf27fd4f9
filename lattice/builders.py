"""Vectorised builders of the paper's square lattice (PHYSICS.md, "The lattice model").

A block of nx x ny square elements of edge r0 = 1; node (i, j) sits at (i, j), rows counted from
the bottom. Every element carries
  * two diagonal springs            K = G_e / 6          (k1 / 2 with k1 = G/3)
  * four edge springs, each shared  K = sum over the elements that share the edge of G_e / 12
    (interior edge: G/6; free or outer edge: G/12; film-substrate edge: (Gf + Gs)/12)
  * one area term (improper), atoms ordered (bottom-left, top-right, top-left, bottom-right),
    the order of the published data files.
LAMMPS's harmonic bond is E = K r^2 with r0 = 0, so K is half the spring constant k.

Bond types are numbered by distinct stiffness; each lattice records the stiffness of every type.
Nothing here knows LAMMPS beyond these conventions.

A graded lattice (`graded_block`, `graded_bilayer`) keeps this spacing-1 lattice in the top rows and
coarser square elements of the same energy below (spacing 2, 4, ...). An element of side a stores
W(F) a^2 under an affine map with the same spring constants and the area term's A0 = a^2
(PHYSICS.md), so only A0 changes with the spacing. The nodes of a fine row that have no coarse
partner below ("hanging nodes") are tied to the linear interpolation of their two coarse
neighbours (`Ties`): without the tie such a node has elements on one side only and the affine
patch test fails.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Material:
    """Shear modulus G and Lame's lambda of one layer (units of the substrate's G)."""

    G: float
    lam: float

    def __post_init__(self):
        if not (np.isfinite(self.G) and self.G > 0):
            raise ValueError(f"shear modulus G must be positive and finite, got {self.G}")
        if not (np.isfinite(self.lam) and self.lam > 0):
            raise ValueError(f"Lame constant lam must be positive and finite, got {self.lam}")


@dataclass(frozen=True)
class Ties:
    """Hanging nodes and their masters: x[hanging[k]] = sum_j weights[k, j] x[masters[k, j]].

    hanging: (m,) zero-based atom indices; masters: (m, 2) zero-based; weights: (m, 2), each row
    summing to 1 (an interpolation, so that affine fields are reproduced)."""

    hanging: np.ndarray
    masters: np.ndarray
    weights: np.ndarray


@dataclass(frozen=True)
class Grading:
    """Layout of a graded lattice, from the top down: `fine_rows` element rows of spacing 1, then
    `transition_rows` rows of each spacing 2, 4, ... below `coarsest_spacing` (a power of two),
    then rows of `coarsest_spacing` down to the bottom."""

    fine_rows: int
    coarsest_spacing: int
    transition_rows: int = 4

    def __post_init__(self):
        _check_count("fine_rows", self.fine_rows)
        _check_count("transition_rows", self.transition_rows)
        c = _check_count("coarsest_spacing", self.coarsest_spacing)
        if c & (c - 1):
            raise ValueError(f"coarsest_spacing must be a power of two, got {c}")


@dataclass
class Lattice:
    """Atoms, springs and area elements of a lattice model, as plain arrays.

    positions: (n, 2) reference coordinates; atom ids are row index + 1.
    bonds: (m, 2) zero-based atom indices; bond_type: (m,) one-based types, bond_K[type-1] = K.
    elements: (e, 4) zero-based atom indices in the published order; element_type: (e,)
    one-based, materials[type-1] is that type's material.
    atom_type: (n,) one-based (1 = solid, 2 = indenter).
    box: ((xlo, xhi), (ylo, yhi)); periodic_x says whether x wraps.
    element_area: (types,) reference area A0 of each element type (None: all 1, spacing 1).
    ties: hanging nodes of a graded lattice (None: there are none).
    """

    positions: np.ndarray
    atom_type: np.ndarray
    bonds: np.ndarray
    bond_type: np.ndarray
    bond_K: np.ndarray
    elements: np.ndarray
    element_type: np.ndarray
    materials: tuple
    box: tuple
    periodic_x: bool
    groups: dict = field(default_factory=dict)
    element_area: np.ndarray | None = None
    ties: Ties | None = None

    @property
    def type_area(self) -> np.ndarray:
        """A0 of every element type."""
        if self.element_area is None:
            return np.ones(len(self.materials))
        return np.asarray(self.element_area, dtype=float)

    @property
    def n_atoms(self) -> int:
        return len(self.positions)

    @property
    def n_solid_atoms(self) -> int:
        return int(np.count_nonzero(self.atom_type == 1))


def _check_count(name, value, minimum=1):
    if int(value) != value or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return int(value)


def layered_block(nx: int, layer_rows, layer_materials, periodic_x: bool = False) -> Lattice:
    """A block nx elements wide made of horizontal layers stacked from the bottom.

    layer_rows[k] element rows of layer_materials[k]; the improper type of an element is its
    layer index + 1. With periodic_x the right column of nodes is the left one (nx columns of
    nodes, box length nx), which needs nx >= 3 so that no spring joins a node to itself twice.
    """
    nx = _check_count("nx", nx, 3 if periodic_x else 1)
    layer_rows = [_check_count("layer rows", r) for r in layer_rows]
    if len(layer_rows) != len(layer_materials):
        raise ValueError("one material per layer is needed")
    materials = tuple(layer_materials)
    ny = sum(layer_rows)
    ncol = nx if periodic_x else nx + 1

    # nodes, row-major from the bottom: index = j * ncol + i
    jj, ii = np.meshgrid(np.arange(ny + 1), np.arange(ncol), indexing="ij")
    positions = np.column_stack([ii.ravel(), jj.ravel()]).astype(float)

    def node(i, j):
        return j * ncol + (i % ncol if periodic_x else i)

    # elements (i, j) for i < nx, j < ny, with their layer
    ej, ei = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    ei, ej = ei.ravel(), ej.ravel()
    element_layer = np.repeat(np.arange(len(layer_rows)), np.asarray(layer_rows) * nx)
    G_elem = np.array([m.G for m in materials])[element_layer]
    elements = np.column_stack(
        [node(ei, ej), node(ei + 1, ej + 1), node(ei, ej + 1), node(ei + 1, ej)]
    )

    # diagonals: one per element and diagonal, K = G_e / 6
    diag = np.vstack([elements[:, [0, 1]], elements[:, [2, 3]]])
    diag_K = np.concatenate([G_elem, G_elem]) / 6.0

    # edges: accumulate G_e / 12 from every element on the edge, keyed by a unique edge index
    n_h = ncol * (ny + 1)  # horizontal edge (i, j) -> (i+1, j) has key j * ncol + i
    h_key = np.concatenate([ej * ncol + ei, (ej + 1) * ncol + ei])  # bottom, top edge
    v_key = n_h + np.concatenate([ej * ncol + ei, ej * ncol + (ei + 1) % ncol if periodic_x
                                  else ej * ncol + ei + 1])  # left, right edge
    keys = np.concatenate([h_key, v_key])
    edge_K_all = np.zeros(n_h + ncol * ny)
    np.add.at(edge_K_all, keys, np.tile(G_elem, 4) / 12.0)
    used = np.flatnonzero(edge_K_all)
    is_h = used < n_h
    k = np.where(is_h, used, used - n_h)
    ki, kj = k % ncol, k // ncol
    edge_a = kj * ncol + ki
    edge_b = np.where(is_h, node(ki + 1, kj), node(ki, kj + 1))
    edges = np.column_stack([edge_a, edge_b])

    bonds = np.vstack([diag, edges])
    K = np.concatenate([diag_K, edge_K_all[used]])
    # bond types by distinct stiffness; rounding merges sums of floats that differ by round-off,
    # and each type keeps an unrounded representative
    _, first, bond_type = np.unique(np.round(K, 12), return_index=True, return_inverse=True)
    bond_K = K[first]

    lattice = Lattice(
        positions=positions,
        atom_type=np.ones(len(positions), dtype=int),
        bonds=bonds,
        bond_type=bond_type + 1,
        bond_K=bond_K,
        elements=elements,
        element_type=element_layer + 1,
        materials=materials,
        box=((0.0, float(nx)), (0.0, float(ny))),
        periodic_x=periodic_x,
    )
    lattice.groups.update(_edge_groups(positions, nx, ny, periodic_x))
    return lattice


def _edge_groups(positions, nx, ny, periodic_x):
    x, y = positions[:, 0], positions[:, 1]
    groups = {"bottom": np.flatnonzero(y == 0), "top": np.flatnonzero(y == ny)}
    if not periodic_x:
        groups["left"] = np.flatnonzero(x == 0)
        groups["right"] = np.flatnonzero(x == nx)
    return groups


def block(nx: int, ny: int, material: Material, periodic_x: bool = False) -> Lattice:
    """A single-material block of nx x ny elements."""
    return layered_block(nx, [ny], [material], periodic_x)


def bilayer(nx: int, substrate_rows: int, film_rows: int, substrate: Material, film: Material,
            periodic_x: bool = True) -> Lattice:
    """A film of film_rows element rows (type 2) on a substrate of substrate_rows rows (type 1)."""
    return layered_block(nx, [substrate_rows, film_rows], [substrate, film], periodic_x)


def graded_bands(H: int, grading: Grading) -> list:
    """(spacing, element rows) of every band of a graded lattice H high, from the bottom.

    The height left below the fine and transition bands is filled with rows of the coarsest
    spacing c; what is left of it (less than c) is made up by one more row of each spacing 2^k
    whose bit k is set in it, so the layout fits any H and no band is more than one row longer
    than asked."""
    c = grading.coarsest_spacing
    finer = [1 << k for k in range(c.bit_length() - 1)]  # 1, 2, ..., c / 2
    rows = {s: grading.fine_rows if s == 1 else grading.transition_rows for s in finer}
    rest = H - sum(s * r for s, r in rows.items())
    if rest < c:
        raise ValueError(f"H = {H} is too small for {grading}: the fine and transition bands "
                         f"take {H - rest} rows and at least one row of spacing {c} is needed")
    for s in finer:
        rows[s] += bool((rest % c) & s)
    rows[c] = rest // c
    return [(s, rows[s]) for s in sorted(rows, reverse=True)]


def graded_layout(L: int, H: int, layer_rows, grading: Grading, periodic_x: bool = False) -> list:
    """The bands (`graded_bands`) of a graded block L wide, H high with layers of `layer_rows`
    rows from the bottom, after the rules that make one: L a multiple of the coarsest spacing c
    (the coarse elements tile the width; at least 3 c if periodic, as `layered_block`'s 3), the
    layers adding up to H, the fine and transition bands fitting in H, and only the bottom layer
    reaching below the fine band (a coarse element never straddles two materials). Raises
    ValueError naming the broken rule; builds nothing, so a caller can check a layout before
    any work."""
    c = grading.coarsest_spacing
    L = _check_count("L", L, 3 * c if periodic_x else c)
    H = _check_count("H", H)
    if L % c:
        raise ValueError(f"L = {L} must be a multiple of the coarsest spacing {c}")
    layer_rows = [_check_count("layer rows", r) for r in layer_rows]
    if sum(layer_rows) != H:
        raise ValueError(f"the layers' rows {layer_rows} must add up to H = {H}")
    bands = graded_bands(H, grading)
    coarse_height = sum(s * r for s, r in bands if s > 1)
    if layer_rows[0] < coarse_height:
        raise ValueError(f"the bottom layer ({layer_rows[0]} rows) must reach the fine band "
                         f"({coarse_height} rows of coarser spacing below it): raise fine_rows")
    return bands


def graded_layered_block(L: int, H: int, layer_rows, layer_materials, grading: Grading,
                         periodic_x: bool = False) -> Lattice:
    """A graded block L wide, H high: layers stacked from the bottom as in `layered_block`
    (layer_rows[k] rows of height 1 of layer_materials[k]), meshed in the bands of
    `graded_bands` under the rules of `graded_layout`.

    Element types are (spacing, layer) pairs, ordered by spacing then layer (the spacing-1 types
    come first, numbered as in `layered_block` when every layer has spacing-1 elements); each
    type's A0 = spacing^2 (`Lattice.element_area`). Springs follow the rule of the uniform
    lattice per element (diagonals G_e / 6, edges G_e / 12 summed over the elements sharing the
    node pair), so a coarse edge along a fine-coarse interface is a spring of its own next to the
    fine edges over the same span. Nodes are ordered row by row from the bottom, each row by x.
    """
    if len(layer_rows) != len(layer_materials):
        raise ValueError("one material per layer is needed")
    bands = graded_layout(L, H, layer_rows, grading, periodic_x)
    L, H, c = int(L), int(H), grading.coarsest_spacing
    layer_rows = [int(r) for r in layer_rows]
    layer_top = np.cumsum(layer_rows)

    corners, spacing, layer = [], [], []
    y0 = 0
    for s, rows in bands:
        yj, xi = np.meshgrid(y0 + s * np.arange(rows), s * np.arange(L // s), indexing="ij")
        xi, yj = xi.ravel(), yj.ravel()
        corners.append(np.stack([np.column_stack(p) for p in
                                 ((xi, yj), (xi + s, yj + s), (xi, yj + s), (xi + s, yj))], axis=1))
        spacing.append(np.full(len(xi), s))
        layer.append(np.searchsorted(layer_top, yj, side="right"))
        y0 += s * rows
    corners, spacing, layer = (np.concatenate(a) for a in (corners, spacing, layer))

    # nodes: unique integer coordinates, keyed row-major from the bottom
    width = L + 1
    if periodic_x:
        corners[..., 0] %= L
    node_keys, elements = np.unique(corners[..., 1] * width + corners[..., 0], return_inverse=True)
    elements = elements.reshape(-1, 4)
    positions = np.column_stack([node_keys % width, node_keys // width]).astype(float)
    n = len(positions)

    n_layers = len(layer_rows)
    type_keys, element_type = np.unique(spacing * n_layers + layer, return_inverse=True)
    materials = tuple(layer_materials[k % n_layers] for k in type_keys)
    element_area = (type_keys // n_layers).astype(float) ** 2
    G_elem = np.array([m.G for m in layer_materials])[layer]

    diag = np.vstack([elements[:, [0, 1]], elements[:, [2, 3]]])
    diag_K = np.concatenate([G_elem, G_elem]) / 6.0
    edge_pairs = np.sort(np.vstack([elements[:, [0, 3]], elements[:, [3, 1]],
                                    elements[:, [1, 2]], elements[:, [2, 0]]]), axis=1)
    edge_keys, edge_index = np.unique(edge_pairs[:, 0] * n + edge_pairs[:, 1], return_inverse=True)
    edge_K = np.bincount(edge_index, weights=np.tile(G_elem, 4) / 12.0)
    edges = np.column_stack([edge_keys // n, edge_keys % n])
    bonds = np.vstack([diag, edges])
    K = np.concatenate([diag_K, edge_K])
    _, first, bond_type = np.unique(np.round(K, 12), return_index=True, return_inverse=True)

    # hanging nodes: on each interface, the fine nodes between two coarse ones
    hanging, masters = [], []
    y0 = 0
    for (s_lo, rows), (s_hi, _) in zip(bands[:-1], bands[1:]):
        y0 += s_lo * rows
        x = s_hi * (2 * np.arange(L // s_lo) + 1)
        right = (x + s_hi) % L if periodic_x else x + s_hi
        for xs, out in ((x, hanging), (x - s_hi, masters), (right, masters)):
            out.append(np.searchsorted(node_keys, y0 * width + xs))
    ties = None
    if hanging:
        m = np.concatenate(hanging)
        ties = Ties(hanging=m, masters=np.column_stack([np.concatenate(masters[0::2]),
                                                        np.concatenate(masters[1::2])]),
                    weights=np.full((len(m), 2), 0.5))

    lattice = Lattice(
        positions=positions,
        atom_type=np.ones(n, dtype=int),
        bonds=bonds,
        bond_type=bond_type + 1,
        bond_K=K[first],
        elements=elements,
        element_type=element_type + 1,
        materials=materials,
        box=((0.0, float(L)), (0.0, float(H))),
        periodic_x=periodic_x,
        element_area=element_area,
        ties=ties,
    )
    lattice.groups.update(_edge_groups(positions, L, H, periodic_x))
    return lattice


def graded_block(L: int, H: int, material: Material, grading: Grading,
                 periodic_x: bool = False) -> Lattice:
    """A single-material graded block L wide, H high (`graded_layered_block`)."""
    return graded_layered_block(L, H, [H], [material], grading, periodic_x)


def graded_bilayer(L: int, H: int, h: int, substrate: Material, film: Material, grading: Grading,
                   periodic_x: bool = True) -> Lattice:
    """A graded bilayer L wide, H high, the top h rows film (type 2, as in `bilayer`), the film
    and the substrate's top rows at spacing 1 (`graded_layered_block`)."""
    return graded_layered_block(L, H, [H - h, h], [substrate, film], grading, periodic_x)


def indenter_arc(R: float, center, reach: float, spacing: float = 1.0) -> np.ndarray:
    """Particles spaced `spacing` along the circle of radius R about `center`, lowest point first.

    Only the lower part of the arc within `reach` above its lowest point is kept (the published
    scripts drop everything more than 50 above it); the rest can never touch the solid.
    Returns (n, 2) positions, symmetric about the vertical axis through the center.
    """
    if not R > 0:
        raise ValueError(f"indenter radius R must be positive, got {R}")
    if spacing <= 0 or spacing > R:
        raise ValueError(f"indenter spacing must be in (0, R], got {spacing}")
    reach = min(float(reach), 2.0 * R)
    # angle from the bottom at which the arc rises `reach` above its lowest point
    theta_max = np.arccos(max(-1.0, 1.0 - reach / R))
    dtheta = spacing / R
    k = np.arange(1, int(np.floor(theta_max / dtheta + 1e-12)) + 1)
    theta = np.concatenate([[0.0], k * dtheta, -k * dtheta])
    cx, cy = center
    return np.column_stack([cx + R * np.sin(theta), cy - R * np.cos(theta)])
