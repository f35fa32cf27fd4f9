r"""Wrinkling of a stiff film on a soft substrate (paper Sec. 3): onset by bifurcation analysis of
the flat compressed bilayer, then the post-buckling path by continuation in strain.

Body and loading. A substrate (``Gs, lam_s``) of height ``H - h`` under a film (``Gf, lam_f``) of
thickness ``h``, plane strain, periodic in x with cell length ``L``; the bottom ``y = 0`` is held
in y (free in x; the x translation is removed by holding one bottom node in x); the top is free.
Compression shrinks the periodic cell, ``L -> L (1 - strain)``: the tie
``u_x(L, y) = u_x(0, y) - strain L``, with the load parameter of :class:`fem.newton.NewtonSolver`
equal to the strain.

Flat state. Before wrinkling the state is homogeneous in each layer, ``F_m = diag(1 - strain,
t_m)``, with each layer's lateral stretch from its own free lateral face,

.. math::

    P_{yy}\big(\operatorname{diag}(1 - \varepsilon, t_m)\big) = 0, \qquad m = s, f,      \tag{F}

solved with the FEM's material derivatives (:func:`flat_lateral_stretch`; no second copy of the
stress formula). The displacement is ``u_x = -eps x`` and ``u_y`` piecewise linear in y with a kink
at the interface, which the P2 / P1 (discontinuous across materials) spaces hold exactly.

Bifurcation (neutral stability). On a cell of one wavelength ``Lc`` the flat state's Hessian
(the Schur complement of the mixed tangent, i.e. the Hessian of the reduced energy) is block
diagonal in the wave count n of a perturbation. The subspace of perturbations odd under a half
period shift,

.. math::

    \delta u(x + L_c/2, y) = -\delta u(x, y),                                               \tag{A}

holds n = 1, 3, 5, ... and neither the homogeneous modes (n = 0) nor the half-wavelength ones
(n = 2); it is represented exactly on the half cell ``[0, Lc/2]`` with antiperiodic ties (A),
which also removes the rigid x translation. The critical strain of ``Lc`` is the root, in strain,
of the lowest eigenvalue ``omega(eps)`` of that restricted Hessian (shift-invert subspace
iteration about a shift placed below the spectrum by inertia counts of an LDL^T-like
factorisation, as in :meth:`fem.newton.NewtonSolver.lowest_modes`). Over a range of ``Lc`` this is the
neutral-stability curve eps_c(Lc); its minimum is the onset (:func:`neutral_stability_curve`).
The cell meshes of all ``Lc`` share one topology and are stretched in x only, so eps_c(Lc) is a
smooth function of ``Lc`` (a mesh that changes with ``Lc`` would put discretisation noise into the
flat minimum and move the wavelength far more than the strain).

Post-buckling (:func:`compress_bilayer`). On the cell ``L`` holding ``n_waves`` wrinkles, the
imperfection is geometric (a stress-free wavy reference body): the n-wave critical mode (the
lowest eigenvector of the flat L-cell with n waves, at its critical strain) of top-surface
amplitude ``seed_amplitude``, plus a much smaller period-doubling component (the same mode
modulated by ``cos(2 pi (n/2) x / L + phase)``, which has period ``2 L / n``) so that the
period-doubling bifurcation is not suppressed by symmetry. At each strain an energy-descent Newton
equilibrium with ``on_unstable="perturb"`` (an unstable equilibrium, detected by inertia, is pushed
onto the stable branch). The path stops with :class:`SurfaceSelfContact` when the top surface
overlaps itself (a polyline self-intersection, periodic images included; the strain of first
contact is then bracketed by bisection): the FEM body has no self-contact, so past that point its
equilibria are unphysical. If Newton cannot follow the path (e.g. a fold snapping shut) it stops
with :class:`PathStopped`. Both carry the last good strain and state; no overlapping, inverted
(J <= 0: the solver's guard) or non-finite state is ever recorded.

Only raw surface data leave this module; amplitudes, spectra, onset fits and period doubling are
defined once in the comparison layer (``fem_vs_lattice.physics.surface``).
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np
import scipy.sparse as sp
from scipy.optimize import brentq, minimize_scalar

from .constraints import Constraints
from .export import write_vtu
from .linalg import symmetric_lu
from .material import NeoHookean, invariant_derivatives
from .mesh import BodyMesh, graded_rectangle
from .newton import NewtonOptions, NewtonSolver, SolverFailed, State
from .solid import Solid

__all__ = ["flat_lateral_stretch", "flat_displacement", "bilayer_cell_mesh", "bilayer_solid",
           "FlatCellStability", "cell_critical_strain", "neutral_stability_curve",
           "compress_bilayer", "PathStopped", "SurfaceSelfContact", "surface_self_intersects",
           "surface_self_gap",
           "DEFAULT_MESH", "DEFAULT_STRAINS"]

#: Default mesh of a wrinkle cell: x intervals per wavelength at the top (None: the smallest
#: even number >= 32 that keeps the top elements no longer than ``max_aspect`` times the film's
#: row height; longer P2 elements bend too stiffly, e.g. +2 % on the onset strain at Gf/Gs = 1e4
#: with 32 intervals), elements through the film, row-height growth below it and the largest
#: element size deep down (convergence numbers in tests/test_fem_wrinkle.py).
DEFAULT_MESH = dict(cells_per_wavelength=None, max_aspect=1.4, film_layers=2, growth=1.25, bulk_size=40.0)

#: Output strains of the post-buckling path: fine steps through the onset (about 0.024 at the
#: paper's parameters), where the amplitude grows fastest, coarse ones beyond.
DEFAULT_STRAINS = np.unique(np.round(np.concatenate([
    np.arange(0.0, 0.018, 0.002), np.arange(0.018, 0.035, 0.0005), np.arange(0.035, 0.25 + 1e-9, 0.005)]), 6))


# ---------------------------------------------------------------------------------- input
def _positive(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number (allowed: 0 < {name} < inf), got {value!r}")
    return value


def _check_bilayer(Gs, lam_s, Gf, lam_f, h, H):
    vals = {k: _positive(k, v) for k, v in dict(Gs=Gs, lam_s=lam_s, Gf=Gf, lam_f=lam_f, h=h, H=H).items()}
    if vals["h"] >= vals["H"]:
        raise ValueError(f"film thickness h={vals['h']} must be smaller than the body height H={vals['H']}")
    return vals


def _materials(Gs, lam_s, Gf, lam_f):
    return {"substrate": NeoHookean(Gs, lam_s), "film": NeoHookean(Gf, lam_f)}


def _mesh_options(options):
    unknown = set(options) - set(DEFAULT_MESH)
    if unknown:
        raise ValueError(f"unknown mesh option(s) {sorted(unknown)}; allowed: {sorted(DEFAULT_MESH)}")
    out = {**DEFAULT_MESH, **options}
    n = out["cells_per_wavelength"]
    if n is not None:
        if int(n) != n or n < 4 or n % 2:
            raise ValueError(f"cells_per_wavelength must be an even integer >= 4, got {n!r}")
        out["cells_per_wavelength"] = int(n)
    _positive("max_aspect", out["max_aspect"])
    return out


def _cells_per_wavelength(mesh, wavelength, h):
    """x intervals per wavelength: as given, or the smallest even number >= 32 with top elements
    at most max_aspect film rows long."""
    if mesh["cells_per_wavelength"] is not None:
        return mesh["cells_per_wavelength"]
    row = h / mesh["film_layers"]
    return max(32, 2 * math.ceil(wavelength / (2 * mesh["max_aspect"] * row) - 1e-9))


# ---------------------------------------------------------------------------------- flat state
def flat_lateral_stretch(material: NeoHookean, stretch):
    """Lateral stretch t of a layer under F = diag(stretch, t) with P_yy = 0 (Eq. F), by Newton on
    P_yy(t) with dP_yy/dt from the material's own derivatives (monotonic: P_yy increases with t)."""
    stretch = _positive("stretch", stretch)
    psi = lambda I1, J: NeoHookean.strain_energy(I1, J, material.G, material.lam)
    t = 1.0 / stretch ** (material.lam / (material.lam + 2 * material.G))   # small-strain guess
    for _ in range(100):
        F = np.array([[[stretch, 0.0], [0.0, t]]])
        d = invariant_derivatives(psi, F, order=2)
        P_yy, dP = float(d.P[0, 3]), float(d.A[0, 3, 3])
        step = -P_yy / dP
        while t + step <= 0:
            step *= 0.5
        t += step
        if abs(step) <= 1e-15 * t:
            return t
    raise RuntimeError(f"flat_lateral_stretch: no convergence for stretch={stretch}")


def flat_displacement(solid: Solid, strain, h):
    """u of the flat compressed state on ``solid`` (Eq. F): u_x = -strain x, u_y piecewise
    linear in y (kink at the interface y = H - h), u_y(0) = 0."""
    stretch = 1.0 - strain
    t_s = flat_lateral_stretch(solid.materials["substrate"], stretch)
    t_f = flat_lateral_stretch(solid.materials["film"], stretch)
    X, Y = solid.node_positions.T
    y_i = solid.body.H - h
    u = np.empty(solid.n_u)
    u[0::2] = -strain * X
    u[1::2] = np.where(Y <= y_i, (t_s - 1.0) * Y, (t_s - 1.0) * y_i + (t_f - 1.0) * (Y - y_i))
    return u


# ---------------------------------------------------------------------------------- meshes
def bilayer_cell_mesh(L, H, h, n_x, *, film_layers=2, growth=1.25, bulk_size=40.0):
    """Periodic bilayer mesh of [0, L] x [0, H] with ``n_x`` x intervals at the top.

    Built by :func:`fem.mesh.graded_rectangle` on the length ``n_x s0`` (s0 = h / film_layers:
    square elements at the top, ``film_layers`` rows through the film, rows growing by ``growth``
    below it up to ``bulk_size``, x intervals merged in pairs deep down) and then stretched in x
    to ``L``: cells of different length get the same topology (smooth dependence on L)."""
    s0 = h / film_layers
    L0 = n_x * s0
    body = graded_rectangle(L0, H, surface_size=min(s0, H), bulk_size=max(bulk_size, s0),
                            film_thickness=h, film_layers=film_layers, growth=growth, periodic=True)
    p = body.mesh.doflocs * np.array([[L / L0], [1.0]])
    mesh = dataclasses.replace(body.mesh, doflocs=p)
    return BodyMesh(mesh=mesh, L=float(L), H=float(H), film_thickness=float(h),
                    material_id=body.material_id, periodic=True)


def bilayer_solid(Gs, lam_s, Gf, lam_f, h, L, H, n_x, formulation="mixed", degree=2, **mesh_options):
    """:class:`~fem.solid.Solid` of the bilayer cell (see bilayer_cell_mesh): mixed Taylor-Hood
    by default; ``formulation``, ``degree`` as in Solid (P1 is displacement-only)."""
    body = bilayer_cell_mesh(L, H, h, n_x, **mesh_options)
    return Solid(body, _materials(Gs, lam_s, Gf, lam_f), formulation=formulation, degree=degree)


def _periodic_constraints(solid):
    """Periodic cell compressed by the strain t: u_x(L) = u_x(0) - t L, u_y(L) = u_y(0); bottom
    held in y; the bottom-left node held in x."""
    right, left = solid.periodic_node_pairs()
    L = solid.body.L
    c = Constraints(solid.n_u)
    c.tie(solid.node_dofs(right, 0), solid.node_dofs(left, 0), lambda t: -t * L)
    c.tie(solid.node_dofs(right, 1), solid.node_dofs(left, 1), 0.0)
    bottom = np.setdiff1d(solid.boundary_nodes("bottom"), right)      # slaves follow their masters
    c.fix(solid.node_dofs(bottom, 1), 0.0)
    corner = left[np.argmin(solid.node_positions[left, 1])]
    c.fix(solid.node_dofs([corner], 0), 0.0)
    return c


# ---------------------------------------------------------------------------------- linear algebra
def _inertia_lu(A, n_p):
    """`fem.linalg.symmetric_lu` of the saddle matrix A and the number of negative eigenvalues of
    its u-Schur complement (negative pivots minus n_p, Haynsworth); None for the count if SuperLU
    pivoted off the diagonal."""
    lu, negative = symmetric_lu(A)
    n = negative()
    return lu, None if n is None else n - n_p


def _lowest_eigenpairs(A, n_u, k=1, block=None, rtol=1e-12, max_iterations=300):
    """k lowest eigenvalues (and eigenvectors, n_u x k) of the Schur complement
    S = A_uu - A_up A_pp^{-1} A_pu of the saddle matrix A (first n_u rows: displacement, the rest
    pressure, A_pp negative definite).

    Shift-invert subspace iteration with Rayleigh-Ritz: with a shift sigma below the spectrum
    (inertia of A - sigma B, B = diag(I_u, 0), has no negative direction of S), the u-block of
    (A - sigma B)^{-1} is (S - sigma I)^{-1}, symmetric positive definite, whose largest
    eigenvalues mu give the lowest omega = sigma + 1/mu. Converges at the rate
    (omega_k - sigma) / (omega_{block+1} - sigma) per iteration (fast: the wrinkle pair is well
    separated from the rest of the spectrum)."""
    n = A.shape[0]
    n_p = n - n_u
    block = max(2 * k, k + 3) if block is None else block
    Bd = sp.diags(np.concatenate([np.ones(n_u), np.zeros(n_p)])).tocsc()
    scale = float(np.abs(A.diagonal()[:n_u]).mean())
    sigma = -1e-6 * scale
    for _ in range(80):
        lu, n_below = _inertia_lu(A - sigma * Bd, n_p)
        if n_below is not None and n_below <= 0:
            break
        sigma *= 4.0
    else:
        raise RuntimeError("no shift below the spectrum found")

    def op(V):
        X = np.zeros((n, V.shape[1]))
        X[:n_u] = V
        return lu.solve(X)[:n_u]

    Q = np.linalg.qr(np.random.default_rng(0).standard_normal((n_u, block)))[0]
    mu_old = None
    for _ in range(max_iterations):
        W = op(Q)
        H = Q.T @ W
        mu, Y = np.linalg.eigh(0.5 * (H + H.T))
        mu, Y = mu[::-1], Y[:, ::-1]
        if mu_old is not None and np.all(np.abs(mu[:k] - mu_old[:k]) <= rtol * np.abs(mu[:k])):
            V = Q @ Y[:, :k]
            return sigma + 1.0 / mu[:k], V
        mu_old = mu
        Q = np.linalg.qr(W @ Y)[0]
    raise RuntimeError(f"shift-invert subspace iteration did not converge in {max_iterations} iterations")


# ---------------------------------------------------------------------------------- stability of the flat cell
class FlatCellStability:
    """Stability of the flat compressed bilayer against perturbations of one wavelength ``Lc``
    (wave counts 1, 3, 5, ... of that cell, Eq. A), on the half cell ``[0, Lc/2]``.

    ``lowest_eigenvalue(strain)``, ``unstable_directions(strain)`` (inertia), ``critical_strain()``
    (root of the lowest eigenvalue) and ``mode(strain)`` (its eigenvector over the half cell).
    ``formulation``, ``degree``: of the cell's Solid (the displacement formulation has no
    pressure unknowns: the Schur complement below is the tangent itself).
    """

    def __init__(self, Gs, lam_s, Gf, lam_f, h, H, Lc, formulation="mixed", degree=2, **mesh_options):
        v = _check_bilayer(Gs, lam_s, Gf, lam_f, h, H)
        self.Lc = _positive("Lc", Lc)
        opts = _mesh_options(mesh_options)
        self.h, self.H = v["h"], v["H"]
        self.Gs, self.Gf = v["Gs"], v["Gf"]
        n_x = _cells_per_wavelength(opts, self.Lc, v["h"]) // 2
        self.cells_per_wavelength = 2 * n_x
        del opts["cells_per_wavelength"], opts["max_aspect"]
        self.solid = bilayer_solid(v["Gs"], v["lam_s"], v["Gf"], v["lam_f"], v["h"], self.Lc / 2,
                                   v["H"], n_x, formulation=formulation, degree=degree, **opts)
        self.T, self.n_red_u = self._antiperiodic_map()
        self.n_red_p = self.T.shape[1] - self.n_red_u
        self.evaluations = 0

    @property
    def dofs(self):
        return self.T.shape[1]

    def _antiperiodic_map(self):
        """Sparse T from the reduced unknowns (free u, then free p) to perturbations of x = [u, p]
        on the half cell: the right edge carries minus the left edge's values (Eq. A; for u and for
        p of the same material at the same height), the bottom is held in y."""
        s = self.solid
        right, left = s.periodic_node_pairs()
        master_u = np.arange(s.n_u)                 # dof whose unknown a dof takes (with sign)
        sign_u = np.ones(s.n_u)
        for k in range(2):
            master_u[s.node_dofs(right, k)] = s.node_dofs(left, k)
            sign_u[s.node_dofs(right, k)] = -1.0
        held = np.zeros(s.n_u, dtype=bool)
        held[s.node_dofs(s.boundary_nodes("bottom"), 1)] = True
        held[master_u[held]] = True                 # a bottom-right y dof holds its master too
        is_master = (master_u == np.arange(s.n_u)) & ~held
        col_u = np.full(s.n_u, -1)
        col_u[is_master] = np.arange(np.count_nonzero(is_master))
        n_ru = int(is_master.sum())
        # pressure dofs: material of each p dof, and its vertex's position
        p_mat = np.zeros(s.n_p, dtype=np.int64)
        p_mat[s.p_dofs.ravel()] = np.repeat(s.body.material_id, s.p_dofs.shape[1])
        xy = s.mesh.p[:, s.p_vertex].T
        tol = 1e-9 * max(s.body.L, s.body.H)
        on_right = np.abs(xy[:, 0] - s.body.L) < tol
        on_left = np.abs(xy[:, 0]) < tol
        key = lambda i: (int(p_mat[i]), round(float(xy[i, 1]) / tol))
        left_of = {key(i): i for i in np.nonzero(on_left)[0]}
        master_p = np.arange(s.n_p)
        sign_p = np.ones(s.n_p)
        for i in np.nonzero(on_right)[0]:
            master_p[i] = left_of[key(i)]
            sign_p[i] = -1.0
        p_master = master_p == np.arange(s.n_p)
        col_p = np.full(s.n_p, -1)
        col_p[p_master] = n_ru + np.arange(np.count_nonzero(p_master))
        rows_u = np.nonzero(~held)[0]
        rows_p = np.arange(s.n_p)
        rows = np.concatenate([rows_u, s.n_u + rows_p])
        cols = np.concatenate([col_u[master_u[rows_u]], col_p[master_p]])
        vals = np.concatenate([sign_u[rows_u], sign_p])
        n_cols = n_ru + int(p_master.sum())
        T = sp.csr_matrix((vals, (rows, cols)), shape=(s.n_dofs, n_cols))
        return T, n_ru

    def flat_state(self, strain):
        u = flat_displacement(self.solid, strain, self.h)
        return u, self.solid.pressure_for(u)

    def restricted_tangent(self, strain):
        """T^T K T: the mixed tangent of the flat state restricted to the perturbations (A)."""
        u, p = self.flat_state(strain)
        K = self.solid.assemble(u, p, order=2)[2]
        self.evaluations += 1
        return (self.T.T @ K @ self.T).tocsc()

    def unstable_directions(self, strain):
        """Negative eigenvalues of the restricted Hessian (0: stable against (A) perturbations)."""
        return _inertia_lu(self.restricted_tangent(strain), self.n_red_p)[1]

    def lowest_eigenvalue(self, strain, k=1):
        return _lowest_eigenpairs(self.restricted_tangent(strain), self.n_red_u, k=k)[0]

    def mode(self, strain):
        """Lowest eigenvector at ``strain`` as a full displacement vector on the half cell
        (node-major, n_u), scaled so that max |u_y| on the top is 1 and u_y(0, H) >= 0."""
        _, vec = _lowest_eigenpairs(self.restricted_tangent(strain), self.n_red_u, k=1)
        full = self.T[:self.solid.n_u, :self.n_red_u] @ vec[:, 0]
        top = self.solid.boundary_nodes("top")
        uy = full[self.solid.node_dofs(top, 1)]
        i0 = top[np.argmin(self.solid.node_positions[top, 0])]
        scale = np.abs(uy).max() * (1.0 if full[2 * i0 + 1] >= 0 else -1.0)
        return full / scale

    def critical_strain(self, guess=None, xtol=1e-7):
        """Strain at which the lowest eigenvalue of the restricted Hessian crosses zero (Brent's
        method, bracketed by inertia). ``guess`` defaults to the thin-film estimate
        (h k)^2 / 12 + (Gs/Gf) / (2 h k), k = 2 pi / Lc."""
        if guess is None:
            hk = 2 * np.pi * self.h / self.Lc
            guess = hk**2 / 12 + (self.Gs / self.Gf) / (2 * hk)
        guess = min(guess, 0.5)
        f = lambda e: float(self.lowest_eigenvalue(e)[0])
        lo, hi = 0.8 * guess, 1.25 * guess
        f_lo, f_hi = f(lo), f(hi)
        while f_lo <= 0:
            hi, f_hi = lo, f_lo
            lo *= 0.7
            f_lo = f(lo)
            if lo < 1e-9:
                raise RuntimeError(f"flat cell Lc={self.Lc} is unstable at vanishing strain")
        while f_hi > 0:
            if hi >= 0.95:
                raise RuntimeError(f"flat cell Lc={self.Lc} stays stable up to strain 0.95")
            lo, f_lo = hi, f_hi
            hi = min(1.3 * hi, 0.95)
            f_hi = f(hi)
        return brentq(f, lo, hi, xtol=xtol, rtol=1e-10)


def cell_critical_strain(Gs, lam_s, Gf, lam_f, h, H, Lc, guess=None, **mesh_options):
    """Critical strain of the flat bilayer for the wavelength Lc (reference length)."""
    return FlatCellStability(Gs, lam_s, Gf, lam_f, h, H, Lc, **mesh_options).critical_strain(guess)


def _critical_mode(cell: FlatCellStability, strain):
    """The critical mode over one full wavelength: the half cell and its antiperiodic copy."""
    s = cell.solid
    m = cell.mode(strain).reshape(-1, 2)
    X = s.node_positions
    second = X[:, 0] > 1e-9 * cell.Lc                   # the x = 0 column appears once
    positions = np.vstack([X, X[second] + [cell.Lc / 2, 0.0]])
    displacement = np.vstack([m, -m[second]])
    top = np.abs(positions[:, 1] - s.body.H) < 1e-9 * s.body.H
    top = np.nonzero(top & (positions[:, 0] < cell.Lc * (1 - 1e-12)))[0]
    top = top[np.argsort(positions[top, 0])]
    return {"x_reference": positions[top, 0].tolist(),
            "uy": displacement[top, 1].tolist(),
            "ux": displacement[top, 0].tolist(),
            "node_positions": positions,
            "displacement": displacement}


def neutral_stability_curve(Gs, lam_s, Gf, lam_f, h, H, wavelengths, *, wavelength_rtol=1e-3,
                            refine=True, formulation="mixed", degree=2, **mesh_options):
    """Neutral-stability curve eps_c(Lc) of the flat bilayer and its minimum (the onset).

    For each reference cell length Lc in ``wavelengths`` (a cell of exactly one wavelength) the
    critical strain (:meth:`FlatCellStability.critical_strain`); then the minimum, refined by a
    bounded Brent search in Lc between the neighbours of the lowest point (to ``wavelength_rtol``).
    ``formulation``, ``degree``: of every cell's Solid (see FlatCellStability).

    Returns dict: the minimum (the onset) as ``critical_strain``, ``wavelength_reference``
    (argmin) and ``wavelength`` (deformed period, reference * (1 - critical_strain)); the curve as
    ``curve = {"wavelength_reference": [...], "critical_strain": [...]}`` (the grid points, without
    the refinement's); ``mode``, the critical mode over one wavelength: ``x_reference``, ``uy``,
    ``ux`` of the top nodes and the full ``node_positions`` / ``displacement`` arrays (max |u_y|
    on top = 1); ``dofs`` (unknowns of one half cell), ``evaluations`` (restricted tangents
    assembled) and ``wall_time_s``.
    """
    tic = time.perf_counter()
    _check_bilayer(Gs, lam_s, Gf, lam_f, h, H)
    Lcs = np.asarray(wavelengths, dtype=float).ravel()
    if Lcs.size < 3 or not np.all(np.isfinite(Lcs)) or np.any(Lcs <= 0) or np.any(np.diff(Lcs) <= 0):
        raise ValueError("wavelengths must be at least 3 positive, increasing cell lengths")
    evaluations = 0
    cells = {}
    mesh = _mesh_options(mesh_options)
    # one topology for the whole curve (smooth in Lc): intervals fixed by the middle wavelength
    mesh["cells_per_wavelength"] = _cells_per_wavelength(mesh, float(np.median(Lcs)), float(h))
    mesh_options = mesh

    def eps_c(Lc, guess=None):
        nonlocal evaluations
        cell = FlatCellStability(Gs, lam_s, Gf, lam_f, h, H, Lc, formulation=formulation,
                                 degree=degree, **mesh_options)
        e = cell.critical_strain(guess)
        evaluations += cell.evaluations
        cells[float(Lc)] = (cell, e)
        return e

    curve = []
    for Lc in Lcs:
        curve.append(eps_c(Lc, guess=curve[-1] if curve else None))
    i = int(np.argmin(curve))
    if i == 0 or i == len(curve) - 1:
        raise ValueError(f"the neutral-stability curve has no interior minimum on the wavelengths "
                         f"given (lowest at Lc={Lcs[i]}): widen the range")
    if refine:
        res = minimize_scalar(lambda Lc: eps_c(Lc, guess=curve[i]), bounds=(Lcs[i - 1], Lcs[i + 1]),
                              method="bounded", options=dict(xatol=wavelength_rtol * Lcs[i]))
        Lc_min = float(res.x)
        if float(Lc_min) not in cells:
            eps_c(Lc_min)
    else:
        Lc_min = float(Lcs[i])
    cell, e_min = cells[Lc_min]
    if e_min > curve[i]:                      # the search may not beat the grid by round-off
        Lc_min, (cell, e_min) = float(Lcs[i]), cells[float(Lcs[i])]
    mode = _critical_mode(cell, e_min)
    evaluations += 1
    return {
        "wavelength_reference": Lc_min,
        "critical_strain": float(e_min),
        "wavelength": Lc_min * (1.0 - e_min),
        "curve": {"wavelength_reference": Lcs.tolist(), "critical_strain": [float(e) for e in curve]},
        "mode": mode,
        "dofs": cell.dofs,
        "cells_per_wavelength": mesh["cells_per_wavelength"],
        "evaluations": evaluations,
        "wall_time_s": time.perf_counter() - tic,
    }


# ---------------------------------------------------------------------------------- post-buckling
class PathStopped(RuntimeError):
    """The compression path was stopped. ``last_good_strain`` is the last strain with a valid
    equilibrium, ``last_good_surface`` its top surface (current x, y of the nodes of
    ``result["x_reference"]``) and ``last_good_state`` the :class:`fem.newton.State`; ``result``
    holds the path at the output strains up to there (same keys as compress_bilayer's)."""

    def __init__(self, message, last_good_strain, result, last_good_state=None, last_good_surface=None):
        super().__init__(message)
        self.last_good_strain, self.result = last_good_strain, result
        self.last_good_state, self.last_good_surface = last_good_state, last_good_surface


class SurfaceSelfContact(PathStopped):
    """The top surface touched itself: an equilibrium at ``contact_strain`` has an overlapping
    surface (no self-contact in the model), while the one at ``last_good_strain`` has none."""

    def __init__(self, message, last_good_strain, contact_strain, result, last_good_state=None,
                 last_good_surface=None):
        super().__init__(message, last_good_strain, result, last_good_state, last_good_surface)
        self.contact_strain = contact_strain


def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def surface_self_intersects(x, y, period):
    """True if the periodic polyline (x, y) (points in order of reference x over one period,
    closed by the first point shifted by ``period`` in x) crosses itself or one of its
    periodic images (segments sharing an end point do not count)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    px = np.append(x, x[0] + period)
    py = np.append(y, y[0])
    a = np.stack([px[:-1], py[:-1], px[1:], py[1:]], axis=1)            # segments (n, 4)
    n = len(a)
    for shift in (0.0, period, -period):
        b = a + np.array([shift, 0.0, shift, 0.0])
        A, Bm = a[:, None, :], b[None, :, :]
        d1 = _orient(A[..., 0], A[..., 1], A[..., 2], A[..., 3], Bm[..., 0], Bm[..., 1])
        d2 = _orient(A[..., 0], A[..., 1], A[..., 2], A[..., 3], Bm[..., 2], Bm[..., 3])
        d3 = _orient(Bm[..., 0], Bm[..., 1], Bm[..., 2], Bm[..., 3], A[..., 0], A[..., 1])
        d4 = _orient(Bm[..., 0], Bm[..., 1], Bm[..., 2], Bm[..., 3], A[..., 2], A[..., 3])
        cross = (d1 * d2 < 0) & (d3 * d4 < 0)
        if shift == 0.0:
            cross &= np.abs(np.arange(n)[:, None] - np.arange(n)[None, :]) > 1
            cross[0, n - 1] = cross[n - 1, 0] = False
        # the closing segment and the image of the first share the point x[0] + period, which
        # the shift reproduces only to round-off: their orientations are then +-1e-20 noise
        # that can read as a crossing (a flat surface was stopped as "self-contact" that way)
        elif shift > 0:
            cross[n - 1, 0] = False
        else:
            cross[0, n - 1] = False
        if np.any(cross):
            return True
    return False


def surface_self_gap(x, y, x_reference, period_reference, period, separation):
    """Smallest distance between two points of the periodic surface (x, y) (its periodic images
    included) whose reference positions are more than ``separation`` apart along the surface:
    it goes to zero as a fold closes, before the surface overlaps itself."""
    x, y, s = (np.asarray(a, float) for a in (x, y, x_reference))
    best = np.inf
    for shift in (0.0, period, -period):
        d = np.hypot(x[:, None] - (x[None, :] + shift), y[:, None] - y[None, :])
        ds = np.abs(s[:, None] - s[None, :])
        ds = np.minimum(ds, period_reference - ds)            # along the periodic surface
        far = ds > separation
        if np.any(far):
            best = min(best, float(d[far].min()))
    return best


def _wave_content(solid, u, top, n):
    """Fraction of the top u_y's Fourier power (over the cell, n >= 1) in wave count n."""
    x = solid.node_positions[top, 0]
    uy = u[solid.node_dofs(top, 1)]
    L = solid.body.L
    ks = np.arange(1, 4 * n + 1)
    c = np.exp(-2j * np.pi * np.outer(ks, x) / L) @ (uy - uy.mean())
    power = np.abs(c) ** 2
    return power[n - 1] / power.sum()


#: mode counts tried in turn for the seed's n-wave mode (each a Lanczos solve)
MODE_SEARCH = (6, 16, 40)


def _imperfection(Gs, lam_s, Gf, lam_f, h, L, H, n_waves, mesh, seed_mode, seed_amplitude,
                  subharmonic_fraction, subharmonic_phase):
    """Flat L-cell solid, its n-wave critical strain and the geometric imperfection (n_nodes, 2)."""
    mesh = {**mesh, "cells_per_wavelength": _cells_per_wavelength(mesh, L / n_waves, h)}
    n_x = mesh["cells_per_wavelength"] * n_waves
    opts = {k: v for k, v in mesh.items() if k not in ("cells_per_wavelength", "max_aspect")}
    solid = bilayer_solid(Gs, lam_s, Gf, lam_f, h, L, H, n_x, **opts)
    top = solid.boundary_nodes("top")
    info = {}
    if seed_mode is None:
        cell = FlatCellStability(Gs, lam_s, Gf, lam_f, h, H, L / n_waves, **mesh)
        e_n = cell.critical_strain()
        info["critical_strain_n_waves"] = e_n
        c = _periodic_constraints(solid)
        solver = NewtonSolver(solid, c)
        strain = e_n * (1 + 1e-3)         # just past the n-wave crossing
        u = flat_displacement(solid, strain, h)
        state = State(strain, u, solid.pressure_for(u))
        # The n-wave pair is the lowest only when n is the cell's critical count. On a long cell
        # the neighbours cross within a fraction of a per cent (paper Sec. 5.1, h = 2, L = 2022:
        # 48 and 49 waves before the 50 the seed asks for, 7e-4 apart), so they come first and
        # the search widens until the pair is among the modes.
        for k in MODE_SEARCH:
            omega, modes = solver.lowest_modes(state, k=k)
            content = [_wave_content(solid, modes[:, j], top, n_waves) for j in range(modes.shape[1])]
            j = int(np.argmax(content))
            if content[j] >= 0.9:
                break
        else:
            raise RuntimeError(f"no {n_waves}-wave mode among the {MODE_SEARCH[-1]} lowest modes of "
                               f"the flat L-cell at strain {strain:.6g} (best wave content "
                               f"{content[j]:.2f}): seed a wave count nearer the critical one")
        mode = modes[:, j]
        info["seed_mode_eigenvalue"] = float(omega[j])
        info["seed_mode_wave_content"] = float(content[j])
    else:
        mode = np.asarray(seed_mode, dtype=float).ravel()
        if mode.shape != (solid.n_u,):
            raise ValueError(f"seed_mode must be a displacement vector of length {solid.n_u} "
                             f"(node-major) on this mesh, got shape {np.shape(seed_mode)}")
    mode = mode.reshape(-1, 2) / np.abs(mode[solid.node_dofs(top, 1)]).max()
    x = solid.node_positions[:, 0]
    modulation = np.cos(2 * np.pi * (n_waves / 2) * x / L + subharmonic_phase)
    delta = seed_amplitude * mode * (1.0 + subharmonic_fraction * modulation)[:, None]
    return solid, delta, info


def _perturbed_solid(solid: Solid, delta):
    """The solid with its mesh vertices moved by ``delta`` (P2 nodes follow on straight edges)."""
    n_v = solid.mesh.p.shape[1]
    mesh = dataclasses.replace(solid.mesh, doflocs=solid.mesh.doflocs + delta[:n_v].T)
    body = dataclasses.replace(solid.body, mesh=mesh)
    return Solid(body, solid.materials)


def compression_newton_options():
    """Default Newton settings of :func:`compress_bilayer`: a snap (to the period-doubled branch,
    a fold closing) is one long descent, so Newton gets room for it (100 iterations a step, steps
    cut down to 1e-6) before the step is cut. No test cuts a run that only creeps: near period
    doubling, runs that look stalled for tens of iterations converge. What bounds a creep instead
    is a budget of 2,000 Newton iterations per solve (one segment between output strains, and
    once more its rescue): a path into a closing fold otherwise creeps on without end, while the
    largest segments that converge take about a tenth of it. A path that exhausts the budget
    stops with :class:`PathStopped` at its last good strain."""
    return NewtonOptions(on_unstable="perturb", max_iterations=100, dt_min=1e-6, iteration_budget=2000)


def compress_bilayer(Gs=2.0, lam_s=40.0, Gf=200.0, lam_f=4000.0, h=2.0, L=337.0, H=300.0,
                     strains=None, *, n_waves=8, seed_mode=None, seed_amplitude=1e-3,
                     subharmonic_fraction=0.05, subharmonic_phase=1.0, vtu_dir=None,
                     vtu_strains=(), progress: Callable | None = None,
                     options: NewtonOptions | None = None, contact_tolerance=1e-3,
                     start: State | None = None, **mesh_options):
    """Post-buckling path of the bilayer cell [0, L] x [0, H] compressed to each of ``strains``.

    strains          increasing output strains (default DEFAULT_STRAINS: 0 .. 0.25, steps of 0.002,
                     0.0005 from 0.018 to 0.035 (the onset), then 0.005)
    n_waves          wrinkles in the cell (its mode is the imperfection's main part)
    seed_mode        None (the flat L-cell's n-wave critical mode) or a displacement vector
                     (n_u, node-major) on the L-cell mesh
    seed_amplitude   top-surface amplitude of the main imperfection (length)
    subharmonic_fraction, subharmonic_phase
                     the mode times (1 + f cos(2 pi (n/2) x / L + phase)): a period-2L/n part
                     with Fourier amplitude f/2 of the main one at wave count n/2
    vtu_dir, vtu_strains
                     VTU snapshots (fem.export) at the output strains nearest to these
    progress         called as progress(strain, record) after each output strain, record: that
                     strain's surface_x, surface_y, newton_iterations, load_steps,
                     unstable_directions, min_J, surface_gap, state (the equilibrium); the
                     path's rescues and wall_time_s so far; its x_reference and solver (as
                     returned), to store the state
    options          NewtonOptions (default :func:`compression_newton_options`:
                     on_unstable="perturb", max_iterations=100, dt_min=1e-6,
                     iteration_budget=2000). A segment between output strains that fails is
                     tried once more from its last equilibrium with 4x the iterations and
                     dt_min / 10 (a fold closing converges slowly; a snap can need a very short
                     first step), with a budget of its own
    contact_tolerance
                     strain bracket to which the first self-contact is located (bisection)
    start            an equilibrium of this same cell (same parameters and imperfection, e.g. a
                     cached one) at a strain on the way: the path goes on from it, and the output
                     strains up to its strain are left out. Each segment between output strains
                     starts afresh from the equilibrium at its lower end, so this is the path a
                     run from strain 0 computes.

    Returns dict: ``strain`` (list), ``x_reference`` (top nodes' reference x in [0, L), sorted;
    flat reference, without the imperfection), ``surface_x``, ``surface_y`` (lists of arrays:
    current positions of those nodes at each strain), ``newton_iterations`` (total per output
    strain), ``load_steps`` (accepted steps per output strain), ``unstable_directions`` and
    ``min_J`` (per output strain), ``surface_gap`` (per output strain, :func:`surface_self_gap`
    with a quarter wavelength's separation: the neck of a closing fold), ``branch_switches`` and
    ``rescues`` (totals), ``dofs``, ``n_waves``, ``L``, ``seed_amplitude``,
    ``subharmonic_fraction``, ``critical_strain_n_waves`` (flat n-wave cell), ``vtu_files``,
    ``wall_time_s``; ``solver`` (the :class:`~fem.newton.NewtonSolver` on the
    imperfect body, load parameter = strain) and ``final_state`` (its last equilibrium), to go
    on from there (e.g. indenting the wrinkled surface).

    Raises :class:`SurfaceSelfContact` when the surface overlaps itself and :class:`PathStopped`
    when Newton cannot follow the path; both carry ``last_good_strain`` and the partial result.
    """
    tic = time.perf_counter()
    v = _check_bilayer(Gs, lam_s, Gf, lam_f, h, H)
    L = _positive("L", L)
    if int(n_waves) != n_waves or n_waves < 1:
        raise ValueError(f"n_waves must be a positive integer, got {n_waves!r}")
    n_waves = int(n_waves)
    seed_amplitude = _positive("seed_amplitude", seed_amplitude)
    if not (0.0 <= float(subharmonic_fraction) < 1.0):
        raise ValueError(f"subharmonic_fraction must be in [0, 1), got {subharmonic_fraction!r}")
    if strains is None:
        strains = DEFAULT_STRAINS
    strains = np.asarray(strains, dtype=float).ravel()
    if strains.size == 0 or np.any(strains < 0) or np.any(strains >= 1) or np.any(np.diff(strains) <= 0):
        raise ValueError("strains must be increasing, in [0, 1)")
    mesh = _mesh_options(mesh_options)
    flat, delta, info = _imperfection(v["Gs"], v["lam_s"], v["Gf"], v["lam_f"], v["h"], L, v["H"],
                                      n_waves, mesh, seed_mode, seed_amplitude,
                                      float(subharmonic_fraction), float(subharmonic_phase))
    solid = _perturbed_solid(flat, delta)
    constraints = _periodic_constraints(solid)
    opts = options or compression_newton_options()
    solver = NewtonSolver(solid, constraints, options=opts)

    top = solid.boundary_nodes("top")
    x_ref_flat = flat.node_positions[top, 0]
    keep = x_ref_flat < L * (1 - 1e-12)                   # x = L is x = 0's periodic copy
    top, x_ref_flat = top[keep], x_ref_flat[keep]
    order = np.argsort(x_ref_flat)
    top, x_ref_flat = top[order], x_ref_flat[order]
    X_top = solid.node_positions[top]

    def surface(state):
        xy = X_top + state.u.reshape(-1, 2)[top]
        return xy[:, 0], xy[:, 1]

    def overlaps(state):
        x, y = surface(state)
        return surface_self_intersects(x, y, L * (1.0 - state.t))

    def self_gap(state):
        x, y = surface(state)
        return surface_self_gap(x, y, x_ref_flat, L, L * (1.0 - state.t), L / n_waves / 4)

    result = {"strain": [], "x_reference": x_ref_flat, "surface_x": [], "surface_y": [],
              "newton_iterations": [], "load_steps": [], "unstable_directions": [], "min_J": [],
              "surface_gap": [],
              "branch_switches": 0, "rescues": 0, "dofs": solver.n_unknowns, "n_waves": n_waves, "L": L,
              "seed_amplitude": seed_amplitude, "subharmonic_fraction": float(subharmonic_fraction),
              "critical_strain_n_waves": info.get("critical_strain_n_waves"),
              "seed_mode_eigenvalue": info.get("seed_mode_eigenvalue"),
              "seed_mode_wave_content": info.get("seed_mode_wave_content"),
              "vtu_files": [], "wall_time_s": None, "solver": solver, "final_state": None}
    vtu_at = set()
    if vtu_dir is not None and len(vtu_strains):
        Path(vtu_dir).mkdir(parents=True, exist_ok=True)
        vtu_at = {int(np.argmin(np.abs(strains - s))) for s in vtu_strains}

    class _Overlap(Exception):
        pass

    last_good = {"state": None}

    def check(state):
        if overlaps(state):
            raise _Overlap(state.t)
        last_good["state"] = state

    rescue = dataclasses.replace(opts, max_iterations=4 * opts.max_iterations, dt_min=0.1 * opts.dt_min)

    def advance(state, eps, dt):
        """Steps to eps; if they fail, once more from the last converged state with four times
        the Newton iterations and tiny steps (a fold closing converges slowly, and a snap to a
        new branch can need a very short step to start). Returns the accepted StepRecords."""
        try:
            sol = solver.solve(t_end=eps, state=state, dt=dt, callback=check)
            return sol.accepted_steps
        except SolverFailed as exc:
            done = [r for r in exc.history if r.accepted]
            solver.options = rescue
            try:
                start = exc.last_state
                sol = solver.solve(t_end=eps, state=start, dt=min(eps - start.t, 1e-4), callback=check)
                result["rescues"] += 1
                return done + sol.accepted_steps
            finally:
                solver.options = opts

    def record(state, acc):
        x, y = surface(state)
        acc = acc or []
        result["strain"].append(float(state.t))
        result["surface_x"].append(x)
        result["surface_y"].append(y)
        result["newton_iterations"].append(int(sum(s.iterations for s in acc)))
        result["load_steps"].append(len(acc))
        ud = [s.unstable_directions for s in acc if s.unstable_directions is not None]
        result["unstable_directions"].append(ud[-1] if ud else None)
        result["min_J"].append(float(solid.min_jacobian(state.u)))
        result["surface_gap"].append(self_gap(state))
        result["branch_switches"] += int(sum(s.branch_switches for s in acc))

    def finish():
        result["wall_time_s"] = time.perf_counter() - tic
        result["final_state"] = last_good["state"]
        return result

    if start is None:
        state = solver.equilibrate(solver.initial_state(0.0))
    elif start.u.shape != (solver.solid.n_u,) or start.p.shape != (solver.solid.n_p,):
        raise ValueError(f"start state of {start.u.size} + {start.p.size} values does not fit this cell "
                         f"({solver.solid.n_u} + {solver.solid.n_p})")
    else:
        state = solver.equilibrate(start)
    last_good["state"] = state
    for k, eps in enumerate(strains):
        if start is not None and eps <= start.t + 1e-12:
            continue
        steps = None
        if eps > state.t:
            dt = eps - (strains[k - 1] if k > 0 else 0.0)
            try:
                steps = advance(state, float(eps), dt)
            except _Overlap as exc:
                good = last_good["state"]
                lo, hi = good.t, float(exc.args[0])
                while hi - lo > contact_tolerance:
                    mid = 0.5 * (lo + hi)
                    try:
                        s_mid = solver.solve(t_end=mid, state=good, dt=mid - good.t).state
                    except SolverFailed:
                        break
                    if overlaps(s_mid):
                        hi = mid
                    else:
                        lo, good = mid, s_mid
                last_good["state"] = good
                finish()
                raise SurfaceSelfContact(
                    f"the top surface touches itself between strain {lo:.4f} (last good) and "
                    f"{hi:.4f} (overlapping); the model has no self-contact, so the path stops",
                    lo, hi, result, good, surface(good)) from None
            except SolverFailed as exc:
                finish()
                good = exc.last_state
                gap = self_gap(good)
                raise PathStopped(f"Newton could not follow the path beyond strain "
                                  f"{exc.t_reached:.4f} (there the smallest gap between parts of "
                                  f"the surface more than a quarter wavelength apart is {gap:.3g}, "
                                  f"film thickness {v['h']:g}): {exc}", float(exc.t_reached), result,
                                  good, surface(good)) from None
            state = last_good["state"]
        elif k == 0 and overlaps(state):
            raise SurfaceSelfContact("the imperfect reference surface overlaps itself", 0.0, 0.0, result)
        record(state, steps)
        if k in vtu_at:
            path = Path(vtu_dir) / f"wrinkle_strain_{eps:.4f}.vtu"
            write_vtu(path, solid, state.u, state.p)
            result["vtu_files"].append(str(path))
        if progress is not None:
            progress(float(eps), dict({key: result[key][-1] for key in
                                       ("surface_x", "surface_y", "newton_iterations", "load_steps",
                                        "unstable_directions", "min_J", "surface_gap")},
                                      state=state, rescues=result["rescues"],
                                      wall_time_s=time.perf_counter() - tic,
                                      x_reference=x_ref_flat, solver=solver))
    return finish()
