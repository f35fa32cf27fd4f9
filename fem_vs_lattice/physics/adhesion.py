r"""The indenter-solid adhesion law the FEM uses, derived from the lattice's discrete structure.

Setting (PHYSICS.md, "Adhesion"; paper Sec. 2, Eq. 1). Square lattice, spacing 1: atoms at
integer ``x`` in rows at depths ``y = 0, -1, -2, ...`` below the surface row ``y = 0``. The
rigid indenter is one layer of particles spaced 1 (arc length) on a circle of radius ``R``.
Only indenter-solid pairs interact, through LAMMPS ``lj/cut`` (not shifted):

.. math::

    V(r) = 4\epsilon\,[(\sigma/r)^{12} - (\sigma/r)^6] \quad (r < r_c),\qquad V = 0 \quad (r \ge r_c).
    \tag{1}

**Which energy.** ``lj/cut`` jumps by ``V(r_c)`` (= -4.9e-4 for eps = 0.5, sigma = 1.5, r_c = 6)
where a pair crosses the cutoff, but LAMMPS never applies that jump as a force: its pair
force is ``-V'(r)`` for ``r < r_c`` and 0 beyond, which is exactly the gradient of the
*shifted* energy ``V(r) - V(r_c)``. The published scripts (``min_style fire`` + Langevin MD)
move atoms by forces only, so the lattice's equilibria, contact forces and hence its effective
adhesion energy are those of the shifted pair energy. :class:`AdhesionLaw` therefore carries

.. math::

    \phi(g) = \text{(registry average of)} \sum_{\text{pairs, } r<r_c} [V(r) - V(r_c)]
    \quad\text{per unit length},                                        \tag{A1}

whose derivative is the registry-averaged LAMMPS force, and ``gamma = -min phi`` is the work
those forces do on separation. What LAMMPS reports as ``pe`` adds ``V(r_c) N(g)``, ``N`` the
number of pairs inside the cutoff per unit length (:meth:`AdhesionLaw.lammps_energy`,
``gamma_lammps_energy``); that is bookkeeping only, and it is *not* a potential of the forces.

**Flat line over the lattice, fixed registry.** A straight line of particles at ``x = s + m``
(``m`` integer), height ``g`` above the surface row; energy per unit length = energy of one
indenter particle:

.. math::

    \phi(g; s) = \sum_{j \ge 0} \sum_n W\!\left(\sqrt{(n-s)^2 + (g+j)^2}\right),
    \qquad W(r) = [V(r) - V(r_c)]\,H(r_c - r).                          \tag{A2}

**Registry average, exactly.** Averaging over the offset ``s`` uniform in [0, 1) turns the
column sum into an integral, :math:`\int_0^1 \sum_n f(n-s)\,ds = \int_{-\infty}^{\infty} f(x)\,dx`,
so the registry-averaged law is a sum over rows of the energy of a particle and a *continuous*
line at distance ``d``:

.. math::

    \bar\phi(g) = \sum_{j \ge 0} E(g + j),\qquad
    E(d) = \int_{-L}^{L} W\!\left(\sqrt{x^2+d^2}\right) dx,\quad L = \sqrt{r_c^2 - d^2},   \tag{A3}

and with :math:`x = d\tan u`, :math:`\int_{-L}^{L}(x^2+d^2)^{-m}dx = 2 d^{1-2m} C_{m-1}(\theta)`,
:math:`C_k(\theta) = \int_0^\theta \cos^{2k}u\,du`, :math:`\theta = \arccos(d/r_c)`:

.. math::

    E(d)   &= 8\epsilon\,[\sigma^{12} d^{-11} C_5 - \sigma^6 d^{-5} C_2] - 2 L\,V(r_c),\\
    E'(d)  &= 8\epsilon\,[-12\sigma^{12} d^{-12} C_6 + 6\sigma^6 d^{-6} C_3],\\
    E''(d) &= 8\epsilon\,[144\sigma^{12} d^{-13} C_6 - 36\sigma^6 d^{-7} C_3] - 2 r_c V'(r_c)/L.  \tag{A4}

So the law is closed form (no table, no spline): energy and traction are exact. Its
smoothness: the shifted pair energy is continuous at ``r_c``, so ``E`` is C1; ``E''`` has an
integrable ``-2 r_c V'(r_c)/L`` spike where a row's distance reaches ``r_c`` (gaps ``g = r_c - j``).
The spike is tiny (``2 r_c V'(r_c) = 5.9e-3`` at eps = 0.5) but infinite exactly at those gaps,
and the FEM starts at ``g = 6 = r_c``; :meth:`AdhesionLaw.stiffness` replaces ``1/L`` by
``1/sqrt(L^2 + l^2)`` (``l = stiffness_regularization``, default 0.05, which touches only
``|g - (r_c - j)| < l^2/(2 r_c) = 2e-4``). Energy and traction are never regularised, so
equilibria are exact; only Newton's tangent is (negligibly) inexact inside those windows.
Without the shift (the ``V(r_c) N`` term) ``E`` would be C0 with an inverse-square-root
spike in the traction itself: the registry average does make the unshifted energy continuous,
but not differentiable, which is another reason the FEM uses (A1).

**Gap.** ``g`` is the distance from the solid's surface row (the FEM's reference top
surface ``y = H``, mapped to its current position) to the indenter's particle line. The law is
per unit *reference* length of the surface; the rows beneath are taken at their reference
depths ``j``. For the curved indenter the law is applied locally (Derjaguin), with the gap from
a surface point to the particle arc, ``g = |x - c| - R`` (:func:`gap_to_cylinder`).

**Small gaps.** Below ``g_floor`` (default ``sigma/2``, where phi is already ~1e4 eps) phi is
continued by its second-order Taylor polynomial at ``g_floor``: finite for every real ``g``
(including ``g <= 0`` at wild line-search trial states), C2, convex and strictly decreasing,
so it stays a large positive energy and a repulsive traction, never NaN.

**Continuum law (the paper's suggestion, Sec. 2).** A line of particles (density 1) at distance
``D`` from a continuum half plane of density 1 with the same cutoff:
:math:`\phi_c(D) = \int_D^{r_c} E(t)\,dt`, evaluated as
:math:`\int_0^{\theta_D} W(D/\cos u)\,2 (D/\cos u)\,u\,D \sin u/\cos^2 u\,du` (polar coordinates,
Gauss-Legendre, analytic integrand); :math:`\phi_c' = -E(D)`. Whether the boundary sits at the
surface row (``D = g``) or half a spacing above it (``D = g - 1/2``, the midpoint-rule picture
of the rows) only shifts phi_c in ``g``: both give the same gamma_c.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize_scalar

from fem.adhesion_term import circle_gap

__all__ = [
    "lj_cut_energy",
    "AdhesionLaw",
    "lattice_adhesion_law",
    "continuum_adhesion_law",
    "discrete_exact_energy",
    "gap_to_cylinder",
    "cylinder_interaction",
]


# ----------------------------------------------------------------------------------------------
# The pair law: the only place Eq. (1) and its derivatives are typed.

def _lj_derivatives(r, eps, sigma):
    """V, V', V'' of the untruncated 12-6 potential (Eq. 1)."""
    s6 = (sigma / r) ** 6
    s12 = s6 * s6
    V = 4.0 * eps * (s12 - s6)
    dV = 4.0 * eps * (-12.0 * s12 + 6.0 * s6) / r
    d2V = 4.0 * eps * (156.0 * s12 - 42.0 * s6) / (r * r)
    return V, dV, d2V


def lj_cut_energy(r, eps, sigma, rc, shifted=False):
    """LAMMPS ``lj/cut`` pair energy, Eq. (1): V(r) for r < rc, 0 beyond.

    ``shifted=True`` gives V(r) - V(rc) inside the cutoff: the energy whose gradient is the
    force LAMMPS applies (``-V'(r)`` for r < rc) -- see the module docstring.
    """
    r = np.asarray(r, dtype=float)
    inside = r < rc
    r_safe = np.where(inside, r, rc)
    V = _lj_derivatives(r_safe, eps, sigma)[0]
    if shifted:
        V = V - _lj_derivatives(float(rc), eps, sigma)[0]
    return np.where(inside, V, 0.0)


# ----------------------------------------------------------------------------------------------
# Closed forms (A3)-(A4).

def _cos_power_integrals(theta, kmax):
    """C_k(theta) = int_0^theta cos^(2k) u du for k = 0..kmax (rows of the result).

    Forward recursion I_n = cos^(n-1) sin / n + (n-1)/n I_(n-2): every term is positive, so it
    is stable on [0, pi/2].
    """
    c, s = np.cos(theta), np.sin(theta)
    out = [theta]
    for k in range(1, kmax + 1):
        n = 2 * k
        out.append(c ** (n - 1) * s / n + (n - 1) / n * out[-1])
    return out


def _line_energy(d, eps, sigma, rc, stiffness_regularization):
    """E(d), E'(d), E''(d) of Eq. (A4): shifted lj/cut energy of a particle and a continuous
    line (density 1) at distance d; zero for d >= rc. ``d`` must be > 0."""
    d = np.asarray(d, dtype=float)
    inside = d < rc
    ds = np.where(inside, d, rc)              # placeholder value where the line is out of range
    L = np.sqrt(np.maximum(rc * rc - ds * ds, 0.0))
    C = _cos_power_integrals(np.arccos(np.clip(ds / rc, -1.0, 1.0)), 6)
    V_rc, dV_rc, _ = _lj_derivatives(float(rc), eps, sigma)
    s6, s12 = sigma ** 6, sigma ** 12
    E = 8.0 * eps * (s12 * ds ** -11 * C[5] - s6 * ds ** -5 * C[2]) - 2.0 * L * V_rc
    dE = 8.0 * eps * (-12.0 * s12 * ds ** -12 * C[6] + 6.0 * s6 * ds ** -6 * C[3])
    L_reg = np.sqrt(L * L + stiffness_regularization ** 2)
    with np.errstate(divide="ignore"):        # l = 0 asks for the bare (infinite) spike at L = 0
        d2E = (8.0 * eps * (144.0 * s12 * ds ** -13 * C[6] - 36.0 * s6 * ds ** -7 * C[3])
               - 2.0 * rc * dV_rc / L_reg)
    zero = np.zeros_like(ds)
    return (np.where(inside, E, zero), np.where(inside, dE, zero), np.where(inside, d2E, zero))


def _rows(rc):
    """Depths j = 0, 1, ... of the rows a particle above the surface can reach (d = g + j < rc)."""
    return np.arange(int(np.ceil(rc)) + 1, dtype=float)


def _registry_average_profile(g, eps, sigma, rc, stiffness_regularization):
    """(A3): phi, dphi/dg, d2phi/dg2 of the registry-averaged law, for g > 0."""
    d = np.asarray(g, dtype=float)[..., None] + _rows(rc)
    E, dE, d2E = _line_energy(d, eps, sigma, rc, stiffness_regularization)
    return E.sum(-1), dE.sum(-1), d2E.sum(-1)


def _pair_offsets(g, rc, registry):
    """Horizontal offsets n - s (columns) and vertical distances g + j (..., rows, 1) of the
    lattice atoms an indenter particle at registry s and gap g can reach."""
    n_max = int(np.ceil(rc)) + 1
    dx = np.arange(-n_max, n_max + 1, dtype=float) - registry
    return dx, np.asarray(g, dtype=float)[..., None, None] + _rows(rc)[:, None]


def _fixed_registry_profile(g, eps, sigma, rc, registry):
    """(A2) summed directly: phi, dphi/dg, d2phi/dg2 at registry s, for g > 0.

    dphi/dg is the (negative) LAMMPS force, sum of V'(r) d/r over pairs inside rc; it jumps by
    V'(rc) d/rc where a pair crosses rc (the shifted energy has a kink there).
    """
    dx, d = _pair_offsets(g, rc, registry)
    r = np.sqrt(dx * dx + d * d)
    inside = r < rc
    r_safe = np.where(inside, r, rc)
    V, dV, d2V = _lj_derivatives(r_safe, eps, sigma)
    V = V - _lj_derivatives(float(rc), eps, sigma)[0]
    dphi = dV * d / r_safe
    d2phi = d2V * (d / r_safe) ** 2 + dV * dx * dx / r_safe ** 3
    total = lambda a: np.where(inside, a, 0.0).sum(axis=(-2, -1))
    return total(V), total(dphi), total(d2phi)


def _lattice_pair_density(g, rc, registry):
    """N(g): pairs inside the cutoff per unit length (registry average: sum_j 2 L_j)."""
    if registry is None:
        d = np.asarray(g, dtype=float)[..., None] + _rows(rc)
        return (2.0 * np.sqrt(np.clip(rc * rc - d * d, 0.0, None)) * (d < rc)).sum(-1)
    dx, d = _pair_offsets(g, rc, registry)
    return ((dx * dx + d * d) < rc * rc).sum(axis=(-2, -1)).astype(float)


_CONTINUUM_NODES, _CONTINUUM_WEIGHTS = np.polynomial.legendre.leggauss(96)


def _continuum_profile(g, eps, sigma, rc, boundary_offset):
    """phi_c(D) = int_D^rc E(t) dt with D = g - boundary_offset (polar form, Gauss-Legendre),
    phi_c' = -E(D), phi_c'' = -E'(D); for D > 0."""
    D = np.asarray(g, dtype=float) - boundary_offset
    inside = D < rc
    Ds = np.where(inside, D, rc)
    theta = np.arccos(np.clip(Ds / rc, -1.0, 1.0))
    u = 0.5 * theta[..., None] * (_CONTINUUM_NODES + 1.0)             # (..., nodes)
    r = Ds[..., None] / np.cos(u)
    W = _lj_derivatives(r, eps, sigma)[0] - _lj_derivatives(float(rc), eps, sigma)[0]
    integrand = W * 2.0 * r * u * Ds[..., None] * np.sin(u) / np.cos(u) ** 2
    phi = 0.5 * theta * (integrand * _CONTINUUM_WEIGHTS).sum(-1)
    E, dE, _ = _line_energy(Ds, eps, sigma, rc, 0.0)
    return (np.where(inside, phi, 0.0), np.where(inside, -E, 0.0), np.where(inside, -dE, 0.0))


def _continuum_pair_density(g, rc, boundary_offset):
    """Area of the disc of radius rc below the boundary line at distance D (the continuum N)."""
    D = np.clip(np.asarray(g, dtype=float) - boundary_offset, -rc, rc)
    return rc * rc * np.arccos(D / rc) - D * np.sqrt(rc * rc - D * D)


# ----------------------------------------------------------------------------------------------
# The law object.

@dataclass(frozen=True, eq=False)
class AdhesionLaw:
    """Interaction energy per unit reference length of the surface, phi(g), Eq. (A1).

    ``energy(g)`` = phi, ``traction(g)`` = -dphi/dg (normal traction per unit reference length,
    positive = repulsive), ``stiffness(g)`` = d2phi/dg2; all vectorised, finite for every real g
    (Taylor continuation below ``g_floor``), zero beyond the interaction range.
    ``gamma = -min phi`` (adhesion energy per unit area; per unit length in 2D) at
    ``equilibrium_gap``. ``lammps_energy(g)`` = phi + V(rc) N(g), the lj/cut energy LAMMPS
    reports (not a potential of its forces); ``gamma_lammps_energy = -min`` of it.
    """

    kind: str                       # "lattice (registry average)", "lattice (registry s=...)", "continuum ..."
    eps: float
    sigma: float
    rc: float
    g_floor: float
    equilibrium_gap: float
    gamma: float
    gamma_lammps_energy: float
    _profile: Callable = field(repr=False)          # g >= g_floor -> (phi, phi', phi'')
    _pair_density: Callable = field(repr=False)     # g -> N(g)
    _floor_taylor: tuple = field(repr=False)        # (phi, phi', phi'') at g_floor

    @classmethod
    def build(cls, kind, eps, sigma, rc, g_floor, profile, pair_density):
        p0, p1, p2 = (float(v) for v in profile(np.array(g_floor)))
        if not (p1 < 0.0 and p2 > 0.0):
            raise ValueError(
                f"g_floor={g_floor} is not in the repulsive core (phi'={p1:.3g}, phi''={p2:.3g}); "
                "choose a smaller g_floor")
        law = cls(kind, float(eps), float(sigma), float(rc), float(g_floor), np.nan, np.nan,
                  np.nan, profile, pair_density, (p0, p1, p2))
        g_eq, phi_min = law._minimise(law.energy)
        _, phi_min_lammps = law._minimise(law.lammps_energy)
        object.__setattr__(law, "equilibrium_gap", g_eq)
        object.__setattr__(law, "gamma", -phi_min)
        object.__setattr__(law, "gamma_lammps_energy", -phi_min_lammps)
        return law

    def _minimise(self, f):
        grid = np.arange(self.g_floor, self.rc + self.g_floor, 1e-3)
        i = int(np.argmin(f(grid)))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(lambda x: float(f(np.array(x))), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        return float(res.x), float(res.fun)

    def evaluate(self, g):
        """(phi, traction, stiffness) at gaps g (any shape)."""
        g = np.asarray(g, dtype=float)
        above = g >= self.g_floor
        near = g < self.rc          # the profile is zero at and beyond rc: evaluated only inside
        phi, dphi, d2phi = np.zeros_like(g), np.zeros_like(g), np.zeros_like(g)
        if near.any():
            phi[near], dphi[near], d2phi[near] = self._profile(np.where(above, g, self.g_floor)[near])
        p0, p1, p2 = self._floor_taylor
        h = g - self.g_floor
        phi = np.where(above, phi, p0 + p1 * h + 0.5 * p2 * h * h)
        dphi = np.where(above, dphi, p1 + p2 * h)
        d2phi = np.where(above, d2phi, p2)
        return phi, -dphi, d2phi

    def energy(self, g):
        return self.evaluate(g)[0]

    def traction(self, g):
        return self.evaluate(g)[1]

    def stiffness(self, g):
        return self.evaluate(g)[2]

    def pair_density(self, g):
        """N(g), indenter-solid pairs inside rc per unit length (area, for the continuum)."""
        return self._pair_density(np.asarray(g, dtype=float))

    def lammps_energy(self, g):
        V_rc = _lj_derivatives(self.rc, self.eps, self.sigma)[0]
        return self.energy(g) + V_rc * self.pair_density(g)


@functools.lru_cache(maxsize=64)
def lattice_adhesion_law(eps=0.5, sigma=1.5, rc=6.0, registry=None, g_floor=None,
                         stiffness_regularization=0.05) -> AdhesionLaw:
    """The lattice's adhesion law: flat indenter particle line (spacing 1) at gap g above the
    surface row of the square lattice (rows at depths 0, 1, 2, ...).

    ``registry=None``: uniform average over the offset s in [0, 1), Eq. (A3)-(A4), closed form.
    ``registry=s``: fixed offset s between indenter particles and lattice columns, Eq. (A2)
    (s = 0: every indenter particle on top of a column; s = 0.5: above the hollows). The
    published indenter (particles at x = R sin(pi k / n), n = floor(pi R)) has its lowest
    particle at x = 0, on top of a column, and stays within 0.012 of that registry for
    |x| < a_cr (R = 90-400): its contact zone is commensurate, close to ``registry=0``.
    ``g_floor`` defaults to sigma / 2.
    """
    g_floor = 0.5 * sigma if g_floor is None else float(g_floor)
    if registry is None:
        kind = "lattice (registry average)"
        profile = functools.partial(_registry_average_profile, eps=eps, sigma=sigma, rc=rc,
                                    stiffness_regularization=stiffness_regularization)
    else:
        registry = float(registry) % 1.0
        kind = f"lattice (registry s={registry:g})"
        profile = functools.partial(_fixed_registry_profile, eps=eps, sigma=sigma, rc=rc,
                                    registry=registry)
    density = functools.partial(_lattice_pair_density, rc=rc, registry=registry)
    return AdhesionLaw.build(kind, eps, sigma, rc, g_floor, profile, density)


@functools.lru_cache(maxsize=64)
def continuum_adhesion_law(eps=0.5, sigma=1.5, rc=6.0, boundary_offset=0.0,
                           g_floor=None) -> AdhesionLaw:
    """The paper's suggestion (Sec. 2): particle line (density 1) over a continuum half plane of
    density 1 whose boundary is ``boundary_offset`` above the surface row; phi_c(g - offset).

    ``boundary_offset=0`` is the paper's picture (gap D = distance line-to-half-space surface);
    ``boundary_offset=0.5`` puts the boundary half a spacing above the top row (each row owns
    the slab |y - y_j| < 1/2). The two differ only by a shift in g: same gamma_c.
    ``g_floor`` defaults to boundary_offset + sigma / 2.
    """
    g_floor = boundary_offset + 0.5 * sigma if g_floor is None else float(g_floor)
    kind = f"continuum half plane (boundary {boundary_offset:g} above the surface row)"
    profile = functools.partial(_continuum_profile, eps=eps, sigma=sigma, rc=rc,
                                boundary_offset=boundary_offset)
    density = functools.partial(_continuum_pair_density, rc=rc, boundary_offset=boundary_offset)
    return AdhesionLaw.build(kind, eps, sigma, rc, g_floor, profile, density)


# ----------------------------------------------------------------------------------------------
# Brute force check.

def discrete_exact_energy(gap, registry, eps=0.5, sigma=1.5, rc=6.0, *, n_indenter=41,
                          n_columns=None, n_rows=None, shifted=True):
    """Total energy of a finite straight indenter line and a finite flat lattice patch, by
    summing Eq. (1) over every indenter-solid pair.

    Indenter: ``n_indenter`` particles at x = registry + m (m = -M..M), y = gap.
    Patch: atoms at integer x in [-n_columns, n_columns], rows y = 0, -1, ..., -(n_rows - 1);
    the defaults (M + rc + 2 columns each side, rc + 2 rows) give every indenter particle its
    complete environment, so energy / n_indenter is the energy per unit length of (A2).
    ``shifted=False`` sums the plain lj/cut energy (what LAMMPS reports).
    """
    M = n_indenter // 2
    n_columns = M + int(np.ceil(rc)) + 2 if n_columns is None else n_columns
    n_rows = int(np.ceil(rc)) + 2 if n_rows is None else n_rows
    xi = registry + np.arange(-M, n_indenter - M, dtype=float)
    xs, ys = np.meshgrid(np.arange(-n_columns, n_columns + 1, dtype=float),
                         -np.arange(n_rows, dtype=float))
    r = np.hypot(xi[:, None] - xs.ravel()[None, :], gap - ys.ravel()[None, :])
    return float(lj_cut_energy(r, eps, sigma, rc, shifted=shifted).sum())


# ----------------------------------------------------------------------------------------------
# Curved indenter (Derjaguin): the one definition of the gap.

def gap_to_cylinder(points, center, R, hessian=False):
    """Gap from surface points to the indenter's particle arc: g = |x - c| - R.

    Returns ``(g, n)`` with ``n = dg/dx = (x - c)/|x - c|`` (unit normal from the centre to the
    point; at the centre itself n = (0, -1), "below"); with ``hessian=True`` also
    ``d2g/dx2 = (I - n n^T) / |x - c|`` (shape (..., 2, 2)). ``points`` has shape (..., 2).
    The geometry itself is `fem.adhesion_term.circle_gap`: the FEM's traction needs it and `fem`
    may not import this package, so the comparison layer uses the FEM's one copy.
    """
    return circle_gap(points, center, R, hessian=hessian)


def cylinder_interaction(law, points, center, R):
    """Locally flat (Derjaguin) indenter energy at surface points, per unit reference length.

    e(x) = phi(g(x)), force on the surface point f = -de/dx = traction(g) n (away from the
    indenter when repulsive), tangent d2e/dx2 = phi'' n n^T + phi' d2g/dx2.
    Returns ``(e, f, K)`` with shapes (...), (..., 2), (..., 2, 2).
    """
    g, n, d2g = gap_to_cylinder(points, center, R, hessian=True)
    phi, t, k = law.evaluate(g)
    K = k[..., None, None] * n[..., :, None] * n[..., None, :] - t[..., None, None] * d2g
    return phi, t[..., None] * n, K
