r"""Adhesion between the body's top surface and a rigid cylinder: a distributed interaction energy.

The interaction is an energy per unit *reference* length of the surface, ``phi(g)``, of the gap
``g`` between a surface point and the indenter (PHYSICS.md, "Adhesion"; the law itself, derived
from the lattice, is built outside this package and passed in):

.. math::

    E_{adh}(u, t) = \int_{\Gamma_{top}} \phi\big(g(x(X), c(t))\big)\,dX,\qquad
    x = X + u(X),\qquad g = |x - c| - R,                                    \tag{Ea}

with ``c(t)`` the centre of the indenter circle (radius ``R``) at load parameter ``t``. On the
displacement trace (P2, or P1) of every top facet, (Ea) is integrated by Gauss-Legendre
quadrature in the reference configuration (``n_q`` points per facet: phi varies over about one
length unit, so facets of size ~1 need several points). With ``N_a`` the trace shape functions
and ``n = dg/dx``:

.. math::

    \frac{\partial E}{\partial u_{ak}} = \sum_q w_q\,\phi'(g_q)\,n_k N_a,\qquad
    \frac{\partial^2 E}{\partial u_{ak}\,\partial u_{bl}} = \sum_q w_q\,N_a N_b
      \big(\phi''\,n_k n_l + \phi'\,\partial^2_{kl} g\big),\qquad
    \partial^2 g = (I - n n^T)/|x - c|.                                   \tag{Eb}

The force the solid exerts on the indenter is ``F = -dE/dc = sum_q w_q phi'(g_q) n_q`` (both
components; with a load parameter that moves ``c`` down by ``t``, ``F_y = dE/dt`` is the work
conjugate of the depth, so ``F_y > 0`` is compressive as in the paper's Eq. 4).

``law`` is any object with ``evaluate(g) -> (phi, traction, stiffness)`` where
``traction = -phi'`` and ``stiffness = phi''`` (vectorised, finite for every real ``g``), or
with separate ``energy``, ``traction`` and ``stiffness`` methods. The gap is computed by
``gap_function(points, center, R, hessian=True) -> (g, n, d2g)``; the default
:func:`circle_gap` is ``g = |x - c| - R``; a caller holding the project's one definition of the
gap passes that one instead.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sp

from .newton import EnergyTerm
from .solid import Solid

__all__ = ["circle_gap", "CylinderAdhesion"]


def circle_gap(points, center, R, hessian=True):
    """Gap from points (..., 2) to a circle: g = |x - c| - R, n = dg/dx, d2g = (I - n n^T)/|x - c|."""
    x = np.asarray(points, dtype=float) - np.asarray(center, dtype=float)
    rho = np.hypot(x[..., 0], x[..., 1])
    safe = rho > 0.0
    rho_s = np.where(safe, rho, 1.0)
    n = np.where(safe[..., None], x / rho_s[..., None], np.array([0.0, -1.0]))
    g = rho - R
    if not hessian:
        return g, n
    d2g = (np.eye(2) - n[..., :, None] * n[..., None, :]) / rho_s[..., None, None]
    return g, n, np.where(safe[..., None, None], d2g, 0.0)


def _law_evaluator(law):
    """(phi, phi', phi'') at g from a duck-typed law object."""
    if hasattr(law, "evaluate"):
        def evaluate(g):
            phi, traction, stiffness = law.evaluate(g)
            return np.asarray(phi), -np.asarray(traction), np.asarray(stiffness)
    elif all(hasattr(law, name) for name in ("energy", "traction", "stiffness")):
        def evaluate(g):
            return np.asarray(law.energy(g)), -np.asarray(law.traction(g)), np.asarray(law.stiffness(g))
    else:
        raise TypeError(f"the adhesion law must have evaluate(g) or energy/traction/stiffness(g) methods, "
                        f"got {law!r}")
    return evaluate


class CylinderAdhesion(EnergyTerm):
    """Eq. (Ea) on the ``boundary`` (default ``top``, the line y = H, possibly carrying a
    geometric imperfection much smaller than its node spacing) of ``solid``.

    law             adhesion law object (see the module docstring)
    radius          indenter radius R
    center          callable t -> (c_x, c_y), the indenter centre at load parameter t
    n_quadrature    Gauss-Legendre points per facet
    interaction_range
                    gap beyond which phi = 0 (default ``law.rc`` if it has one, else inf): quadrature
                    points farther away contribute nothing and are skipped in the Hessian
    gap_function    (points, center, R, hessian=True) -> (g, n, d2g); default :func:`circle_gap`

    ``tangent``: ``"exact"`` (Eq. Eb, the default) or ``"convex"`` (its positive semi-definite
    part: ``max(phi'', 0) n n^T + max(phi', 0) d2g``). The convex one makes every Newton step a
    descent step without shifts; a driver switches to it to get through a snap (the contact
    zipping shut or open), where the exact tangent is indefinite over the whole cohesive zone.
    """

    def __init__(self, solid: Solid, law, radius, center: Callable[[float], np.ndarray], *,
                 n_quadrature=6, boundary="top", interaction_range=None, gap_function=None):
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"indenter radius must be a positive finite number, got {radius!r}")
        if int(n_quadrature) != n_quadrature or n_quadrature < 1:
            raise ValueError(f"n_quadrature must be an integer >= 1, got {n_quadrature!r}")
        self.solid, self.law, self.radius, self.center = solid, law, float(radius), center
        self.tangent = "exact"
        self.negative_curvature_kept = 0.0
        self.last_u = None
        self._evaluate_law = _law_evaluator(law)
        self.gap_function = circle_gap if gap_function is None else gap_function
        rc = getattr(law, "rc", None) if interaction_range is None else interaction_range
        self.interaction_range = np.inf if rc is None else float(rc)
        self.n_u = solid.n_u

        # facets of the (nearly) straight boundary: its nodes sorted along x, degree + 1 per
        # facet. A reference surface carrying a small geometric imperfection (a wrinkle seed)
        # is allowed: sorting along x still orders the chain while its height range stays far
        # below the node spacing
        nodes = solid.boundary_nodes(boundary)
        X = solid.node_positions[nodes]
        nodes, X = nodes[np.argsort(X[:, 0])], X[np.argsort(X[:, 0])]
        spacing = float(np.diff(X[:, 0]).min()) if len(X) > 1 else 0.0
        if not (spacing > 0 and np.ptp(X[:, 1]) < 0.1 * spacing):
            raise ValueError(f"boundary {boundary!r} is not a horizontal line (height range "
                             f"{np.ptp(X[:, 1]):.3g}; allowed: below a tenth of the node spacing "
                             f"{spacing:.3g})")
        k = solid.degree
        if (len(nodes) - 1) % k:
            raise ValueError(f"boundary {boundary!r} has {len(nodes)} nodes: not a chain of degree-{k} facets")
        n_facets = (len(nodes) - 1) // k
        facet_nodes = np.stack([nodes[i:i + k * n_facets:k] for i in range(k + 1)], axis=1)  # (F, k+1), left to right
        X0, X1 = solid.node_positions[facet_nodes[:, 0]], solid.node_positions[facet_nodes[:, -1]]
        if k == 2:
            mid = solid.node_positions[facet_nodes[:, 1]]
            if not np.allclose(mid, 0.5 * (X0 + X1), atol=1e-9 * max(1.0, np.ptp(X[:, 0]))):
                raise ValueError("P2 boundary nodes are not at facet midpoints")
        self.surface_nodes = nodes
        self.facet_nodes = facet_nodes
        s, w = np.polynomial.legendre.leggauss(int(n_quadrature))
        # 1D Lagrange shape functions on [-1, 1], nodes ordered as facet_nodes
        if k == 2:
            N = np.stack([0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)], axis=1)
        else:
            N = np.stack([0.5 * (1.0 - s), 0.5 * (1.0 + s)], axis=1)
        self.N = N                                                      # (Q, nloc)
        length = np.linalg.norm(X1 - X0, axis=1)
        self.weights = 0.5 * length[:, None] * w[None, :]               # (F, Q): dX per point
        self.reference_points = np.einsum("qa,fai->fqi", N, solid.node_positions[facet_nodes])
        self.facet_dofs = (2 * facet_nodes[:, :, None] + np.arange(2)).reshape(len(facet_nodes), -1)

    # -------------------------------------------------------------- kinematics
    def points(self, u):
        """Current positions x of the quadrature points, shape (F, Q, 2)."""
        ue = u.reshape(-1, 2)[self.facet_nodes]                          # (F, nloc, 2)
        return self.reference_points + np.einsum("qa,fai->fqi", self.N, ue)

    def _local(self, u, t, order):
        x = self.points(u)
        c = np.asarray(self.center(t), dtype=float)
        if order == 0:
            g = self.gap_function(x, c, self.radius, hessian=False)[0]
            return g, None, None, None, None, None
        g, n, d2g = self.gap_function(x, c, self.radius, hessian=True)
        phi, dphi, d2phi = self._evaluate_law(g)
        return g, n, d2g, phi, dphi, d2phi

    # -------------------------------------------------------------- EnergyTerm
    def energy(self, u, t):
        g = self._local(u, t, 0)[0]
        phi = self._evaluate_law(g)[0]
        E = float(np.sum(self.weights * phi))
        return E if np.isfinite(E) else np.inf

    def derivatives(self, u, t):
        self.last_u = u          # the solver asks for derivatives at each iterate it accepts
        g, n, d2g, phi, dphi, d2phi = self._local(u, t, 2)
        w = self.weights
        # point force (per unit reference length) and tangent, Eq. (Eb)
        f_q = (w * dphi)[..., None] * n                                           # (F, Q, 2)
        if self.tangent == "convex":
            # keep only the positive semi-definite parts (d2g is PSD): a descent direction for
            # sure, at the price of linear convergence where phi'' < 0 (the attractive tail)
            b = self.negative_curvature_kept
            d2phi = np.maximum(d2phi, 0.0) + b * np.minimum(d2phi, 0.0)
            dphi = np.maximum(dphi, 0.0) + b * np.minimum(dphi, 0.0)
        K_q = (w * d2phi)[..., None, None] * n[..., :, None] * n[..., None, :] \
            + (w * dphi)[..., None, None] * d2g                                   # (F, Q, 2, 2)
        f_e = np.einsum("qa,fqk->fak", self.N, f_q).reshape(len(w), -1)
        grad = np.bincount(self.facet_dofs.ravel(), weights=f_e.ravel(), minlength=self.n_u)
        active = np.any(g < self.interaction_range, axis=1)
        if not active.any():
            return grad, None
        K_e = np.einsum("qa,qb,fqkl->fakbl", self.N, self.N, K_q[active])
        n_loc = self.facet_dofs.shape[1]
        K_e = K_e.reshape(-1, n_loc, n_loc)
        d = self.facet_dofs[active]
        rows = np.repeat(d, n_loc, axis=1).ravel()
        cols = np.tile(d, (1, n_loc)).ravel()
        H = sp.csr_matrix((K_e.ravel(), (rows, cols)), shape=(self.n_u, self.n_u))
        return grad, H

    # -------------------------------------------------------------- outputs
    def indenter_force(self, u, t):
        """Force the solid exerts on the indenter, F = -dE/dc = sum_q w phi'(g) n (2-vector)."""
        g, n, _, _, dphi, _ = self._local(u, t, 2)
        return np.einsum("fq,fqk->k", self.weights * dphi, n)

    def surface(self, u, t):
        """Surface nodes sorted along x: reference x ``X``, current position ``x`` (N, 2) and gap."""
        X = self.solid.node_positions[self.surface_nodes]
        x = X + u.reshape(-1, 2)[self.surface_nodes]
        g = self.gap_function(x, np.asarray(self.center(t), dtype=float), self.radius, hessian=False)[0]
        return {"X": X[:, 0].copy(), "x": x, "gap": g}
