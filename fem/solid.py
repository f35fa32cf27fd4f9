r"""The discretised hyperelastic body: fields, quadrature, and vectorised assembly.

Displacement ``u`` (P2, or P1/P2 in the displacement-only formulation) and, for the mixed
formulation, a P1 field ``p`` that is continuous inside each material and discontinuous
across a material interface (there ``p = lam ln J`` jumps with ``lam``).

Total internal energy (plane strain, per unit out-of-plane thickness)

.. math::

    \Pi(u, p) = \int_\Omega \tilde W(F, p)\,dA \quad\text{(mixed, Eq. Wp of fem.material)},
    \qquad \Pi(u) = \int_\Omega W(F)\,dA \quad\text{(displacement only, Eq. W)},

with ``F = I + grad u`` (:meth:`Solid.deformation_gradient`, the one place it is formed).
In the mixed case ``Pi`` is concave (quadratic) in ``p``. For given ``u`` its maximiser
``p*(u)`` solves the linear problem

.. math::

    \int_\Omega q\,\Big(\ln J - \frac{p}{\lambda}\Big)\,dA = 0\quad\forall q
    \;\Longleftrightarrow\; M_{1/\lambda}\,p = b(u),

(:meth:`Solid.pressure_for`), so the *reduced energy* ``Pi(u, p*(u))`` is a function of ``u``
alone that is minimised at a stable equilibrium; it is what the Newton solver's line search
decreases. Its Hessian is the Schur complement of the mixed tangent
``K_uu - K_up K_pp^{-1} K_pu`` (``K_pp = -M_{1/lam}`` is negative definite), so the Newton step
solved on the symmetric saddle-point system is exactly the Newton step of the reduced energy.

Assembly is written in numpy on scikit-fem's basis gradients (``CellBasis``): element vectors and
matrices for all elements at once, summed into a CSR matrix whose pattern (and the map from element
entries to it) is computed once per degree-of-freedom map and then reused (``np.bincount``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from skfem import CellBasis, ElementTriP1, ElementTriP2, FacetBasis, LinearForm, asm

from .material import NeoHookean, invariant_derivatives
from .mesh import MATERIAL_NAMES, BodyMesh

__all__ = ["Solid", "FORMULATIONS"]

FORMULATIONS = ("mixed", "displacement")
_CHUNK = 4096


@dataclass
class _Pattern:
    """CSR pattern of the assembled matrix for one dof map, and where element entries go."""

    n: int
    indptr: np.ndarray
    indices: np.ndarray
    valid: np.ndarray | None      # mask over element entries kept (None: all)
    slot: np.ndarray              # position in CSR data of every kept element entry


class Solid:
    """A hyperelastic body on a :class:`~fem.mesh.BodyMesh`.

    materials    one :class:`NeoHookean` for the whole body, or a dict naming one per subdomain
                 (``"substrate"``, ``"film"``)
    formulation  ``"mixed"`` (Taylor-Hood P2/P1 u-p, locking free) or ``"displacement"``
    degree       displacement order: 2 (default) or 1 (displacement formulation only)
    intorder     quadrature order (default 4 for P2: exact for the P2 x P2 mass-like terms)

    Degrees of freedom: ``u`` has ``n_u = 2 * n_nodes`` entries, node-major
    (``u[2 a + k]`` is component k at node a, node positions in :attr:`node_positions`);
    ``p`` has ``n_p`` entries. Assembly works on ``x = [u, p]``.
    """

    def __init__(self, body: BodyMesh, materials, formulation="mixed", degree=2, intorder=None):
        if formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
        if degree not in (1, 2):
            raise ValueError(f"degree must be 1 or 2, got {degree!r}")
        if formulation == "mixed" and degree != 2:
            raise ValueError("the mixed formulation is Taylor-Hood P2/P1: degree must be 2")
        self.body, self.mesh = body, body.mesh
        self.formulation, self.degree = formulation, degree
        self.mixed = formulation == "mixed"
        self._set_materials(materials)

        elem = ElementTriP2() if degree == 2 else ElementTriP1()
        if intorder is None:
            intorder = 4 if degree == 2 else 2
        self.basis = CellBasis(self.mesh, elem, intorder=intorder)
        b = self.basis
        n_el = self.mesh.t.shape[1]
        # scalar shape-function gradients dphi[e, q, a, j] and weights w[e, q] = |det| * quad weight
        self.dphi = np.ascontiguousarray(
            np.stack([phi[0].grad for phi in b.basis]).transpose(2, 3, 0, 1))
        self.w = np.ascontiguousarray(b.dx)
        self.n_nodes = b.N
        self.node_positions = b.doflocs.T.copy()
        nodes = b.element_dofs.T                                          # (E, nloc)
        self.n_loc = nodes.shape[1]
        self.n_u = 2 * self.n_nodes
        self.u_dofs = (2 * nodes[:, :, None] + np.arange(2)).reshape(n_el, -1)   # (E, 2 nloc)

        if self.mixed:
            pb = CellBasis(self.mesh, ElementTriP1(), quadrature=b.quadrature)
            self.N_p = np.ascontiguousarray(np.stack([np.asarray(phi[0]) for phi in pb.basis]).transpose(1, 2, 0))
            mat = self.body.material_id
            key = self.mesh.t.T * len(MATERIAL_NAMES) + mat[:, None]       # (vertex, material)
            uniq, inv = np.unique(key.ravel(), return_inverse=True)
            self.n_p = len(uniq)
            self.p_dofs = inv.reshape(n_el, 3)
            self.p_vertex = uniq // len(MATERIAL_NAMES)                     # vertex of each p dof
        else:
            self.N_p = np.zeros((n_el, self.w.shape[1], 0))
            self.n_p = 0
            self.p_dofs = np.zeros((n_el, 0), dtype=np.int64)
            self.p_vertex = np.zeros(0, dtype=np.int64)
        self.n_dofs = self.n_u + self.n_p
        self.element_dofs = np.hstack([self.u_dofs, self.n_u + self.p_dofs])
        self._patterns = {}
        self._pressure_lu = None
        self._pressure_mass = None

    # ---------------------------------------------------------------- materials
    def _set_materials(self, materials):
        present = [MATERIAL_NAMES[i] for i in np.unique(self.body.material_id)]
        if isinstance(materials, NeoHookean):
            materials = {name: materials for name in present}
        if not isinstance(materials, dict):
            raise ValueError(f"materials must be a NeoHookean or a dict {{name: NeoHookean}}, got {materials!r}")
        missing = [name for name in present if name not in materials]
        if missing:
            raise ValueError(f"no material given for subdomain(s) {missing}; the mesh has {present}")
        for name, m in materials.items():
            if not isinstance(m, NeoHookean):
                raise ValueError(f"material for {name!r} must be a NeoHookean, got {m!r}")
        self.materials = dict(materials)
        G = np.zeros(len(MATERIAL_NAMES))
        lam = np.ones(len(MATERIAL_NAMES))
        for i, name in enumerate(MATERIAL_NAMES):
            if name in materials:
                G[i], lam[i] = materials[name].G, materials[name].lam
        self.G = G[self.body.material_id][:, None]          # (E, 1), broadcasts over quadrature
        self.lam = lam[self.body.material_id][:, None]

    # ---------------------------------------------------------------- kinematics
    def deformation_gradient(self, u, elements=slice(None)):
        """F = I + grad u at every quadrature point, shape (E, Q, 2, 2)."""
        ue = u[self.u_dofs[elements]].reshape(-1, self.n_loc, 2)
        # (grad u)_ij = sum_a u_ai dphi_a,j, as a batched (2 x nloc) @ (nloc x 2) product
        F = np.matmul(ue.transpose(0, 2, 1)[:, None], self.dphi[elements])
        F[..., 0, 0] += 1.0
        F[..., 1, 1] += 1.0
        return F

    @staticmethod
    def jacobian(F):
        return F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]

    def pressure_at_quadrature(self, p, elements=slice(None)):
        return np.einsum("ec,eqc->eq", p[self.p_dofs[elements]], self.N_p[elements])

    def _integrand(self, F, p_q, elements, order):
        G, lam = self.G[elements], self.lam[elements]
        if self.mixed:
            return invariant_derivatives(
                lambda I1, J, p: NeoHookean.mixed_energy(I1, J, p, G, lam), F, p_q, order=order)
        return invariant_derivatives(
            lambda I1, J: NeoHookean.strain_energy(I1, J, G, lam), F, order=order)

    def _chunks(self):
        n_el = self.w.shape[0]
        for s in range(0, n_el, _CHUNK):
            yield slice(s, min(s + _CHUNK, n_el))

    # ---------------------------------------------------------------- scalar quantities
    def min_jacobian(self, u):
        """Smallest J = det F over all quadrature points."""
        return min(self.jacobian(self.deformation_gradient(u, e)).min() for e in self._chunks())

    def energy(self, u, p=None):
        """Internal energy Pi(u, p); +inf if J <= 0 at any quadrature point (inadmissible)."""
        total = 0.0
        for e in self._chunks():
            F = self.deformation_gradient(u, e)
            if self.jacobian(F).min() <= 0.0:
                return np.inf
            p_q = self.pressure_at_quadrature(p, e) if self.mixed else None
            psi = self._integrand(F, p_q, e, order=0).psi
            total += np.sum(self.w[e] * psi)
        return float(total)

    def energy_magnitude(self, u, p=None):
        """Sum of the magnitudes of the energy's terms: the scale of its round-off error."""
        total = 0.0
        for e in self._chunks():
            F = self.deformation_gradient(u, e)
            I1, J = np.einsum("eqij,eqij->eq", F, F), self.jacobian(F)
            lnJ = np.log(np.maximum(J, 1e-300))
            mag = self.G[e] * (np.abs(I1 - 2.0) + np.abs(lnJ) + 1e-3)
            if self.mixed:
                p_q = self.pressure_at_quadrature(p, e)
                mag = mag + np.abs(p_q * lnJ) + p_q**2 / self.lam[e]
            else:
                mag = mag + self.lam[e] * lnJ**2
            total += np.sum(self.w[e] * mag)
        return float(total)

    # ---------------------------------------------------------------- pressure projection
    def pressure_mass(self):
        """M_{1/lam}: the P1 mass matrix weighted by 1/lam (K_pp = -M_{1/lam})."""
        if self._pressure_mass is None:
            self._pressure_mass = self._assemble_blocks(lambda e: np.einsum(
                "eq,eqc,eqd->ecd", self.w[e] / self.lam[e], self.N_p[e], self.N_p[e]),
                self.p_dofs, self.n_p)
        return self._pressure_mass

    def pressure_rhs(self, u):
        """b(u) = int q ln J dA for every pressure basis function q (J > 0 assumed)."""
        b = np.zeros(self.n_p)
        for e in self._chunks():
            lnJ = np.log(self.jacobian(self.deformation_gradient(u, e)))
            b += np.bincount(self.p_dofs[e].ravel(), minlength=self.n_p,
                             weights=np.einsum("eq,eqc->ec", self.w[e] * lnJ, self.N_p[e]).ravel())
        return b

    def pressure_for(self, u):
        """p*(u): the stationary (maximising) pressure, M_{1/lam} p = b(u)."""
        if not self.mixed:
            return np.zeros(0)
        if self._pressure_lu is None:
            self._pressure_lu = splu(self.pressure_mass().tocsc())
        return self._pressure_lu.solve(self.pressure_rhs(u))

    def _assemble_blocks(self, element_matrix, dofs, n):
        rows, cols, data = [], [], []
        for e in self._chunks():
            Ke = element_matrix(e)
            d = dofs[e]
            rows.append(np.repeat(d, d.shape[1], axis=1).ravel())
            cols.append(np.tile(d, (1, d.shape[1])).ravel())
            data.append(Ke.ravel())
        return sp.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))

    # ---------------------------------------------------------------- element kernels
    def _element_arrays(self, u, p, e, order):
        """Element energies, vectors (E, ndof_e) and, for order 2, matrices (E, ndof_e, ndof_e)."""
        F = self.deformation_gradient(u, e)
        p_q = self.pressure_at_quadrature(p, e) if self.mixed else None
        d = self._integrand(F, p_q, e, order=order)
        w, dphi = self.w[e], self.dphi[e]
        n_e, n_q, n_loc = dphi.shape[:3]
        # B[e, q, (i j), (a k)] = delta_ik dphi[e, q, a, j]:  dF_ij / du_ak
        B = np.zeros((n_e, n_q, 2, 2, n_loc, 2))
        B[:, :, 0, :, :, 0] = dphi.transpose(0, 1, 3, 2)
        B[:, :, 1, :, :, 1] = dphi.transpose(0, 1, 3, 2)
        B = B.reshape(n_e, n_q, 4, 2 * n_loc)
        Bw = B * w[:, :, None, None]
        energy = np.sum(w * d.psi)
        n_u = 2 * n_loc
        r_u = np.matmul(d.P[:, :, None, :], Bw).sum(axis=1)[:, 0, :]          # (e, 2 nloc)
        if self.mixed:
            N = self.N_p[e]
            Nw = N * w[:, :, None]
            r = np.hstack([r_u, (Nw * d.dq[0][:, :, None]).sum(axis=1)])
        else:
            r = r_u
        if order < 2:
            return energy, r, None
        AB = d.A @ B                                               # (e, q, 4, 2 nloc)
        BwT = Bw.reshape(n_e, n_q * 4, n_u).transpose(0, 2, 1)
        if not self.mixed:
            return energy, r, np.matmul(BwT, AB.reshape(n_e, n_q * 4, n_u))
        K = np.empty((n_e, n_u + 3, n_u + 3))
        K[:, :n_u, :n_u] = np.matmul(BwT, AB.reshape(n_e, n_q * 4, n_u))
        BdF = np.matmul(d.dFdq[0][:, :, None, :], Bw)[:, :, 0, :]              # (e, q, 2 nloc)
        K_up = np.matmul(BdF.transpose(0, 2, 1), N)                            # (e, 2 nloc, 3)
        K[:, :n_u, n_u:] = K_up
        K[:, n_u:, :n_u] = K_up.transpose(0, 2, 1)
        K[:, n_u:, n_u:] = np.matmul((Nw * d.dqdq[0, 0][:, :, None]).transpose(0, 2, 1), N)
        return energy, r, K

    # ---------------------------------------------------------------- global assembly
    def _pattern(self, dof_map):
        """CSR pattern for the map from x = [u, p] to reduced unknowns (-1: eliminated)."""
        key = None if dof_map is None else id(dof_map)
        cached = self._patterns.get(key)
        if cached is not None and (dof_map is None or cached[0] is dof_map):
            return cached[1]
        d = self.element_dofs if dof_map is None else dof_map[self.element_dofs]
        n = self.n_dofs if dof_map is None else int(dof_map.max()) + 1
        rows = np.repeat(d, d.shape[1], axis=1).ravel()
        cols = np.tile(d, (1, d.shape[1])).ravel()
        valid = None
        if dof_map is not None:
            valid = (rows >= 0) & (cols >= 0)
            rows, cols = rows[valid], cols[valid]
        keys = rows.astype(np.int64) * n + cols
        uniq, slot = np.unique(keys, return_inverse=True)
        indices = (uniq % n).astype(np.int32 if n < 2**31 else np.int64)
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(uniq // n, minlength=n), out=indptr[1:])
        pattern = _Pattern(n=n, indptr=indptr, indices=indices, valid=valid, slot=slot)
        self._patterns = {key: (dof_map, pattern)}          # keep one pattern only
        return pattern

    def assemble(self, u, p=None, order=2, dof_map=None, full_gradient=False):
        """Energy, gradient and Hessian of Pi with respect to x = [u, p].

        With ``dof_map`` (an int array over x giving each entry's reduced index, -1 for an
        eliminated one; each x entry feeds at most one reduced unknown) the gradient and Hessian
        are those of the reduced unknowns z with x = S z + const, i.e. S^T g and S^T K S.
        Returns (energy, gradient, csr_matrix or None), and with ``full_gradient`` also the
        unreduced gradient over x as a fourth item. Assumes J > 0 (check with energy()).
        """
        energy, vecs, mats = 0.0, [], []
        for e in self._chunks():
            E_e, r_e, K_e = self._element_arrays(u, p, e, order)
            energy += E_e
            vecs.append(r_e)
            if K_e is not None:
                mats.append(K_e.reshape(-1))
        r_el = np.concatenate(vecs)
        full = None
        if dof_map is None or full_gradient:
            full = np.bincount(self.element_dofs.ravel(), weights=r_el.ravel(), minlength=self.n_dofs)
        if dof_map is None:
            grad = full
        else:
            m = dof_map[self.element_dofs].ravel()
            keep = m >= 0
            grad = np.bincount(m[keep], weights=r_el.ravel()[keep], minlength=int(dof_map.max()) + 1)
        extra = (full,) if full_gradient else ()
        if order < 2:
            return (float(energy), grad, None) + extra
        pat = self._pattern(dof_map)
        data = np.concatenate(mats)
        if pat.valid is not None:
            data = data[pat.valid]
        values = np.bincount(pat.slot, weights=data, minlength=len(pat.indices))
        K = sp.csr_matrix((values, pat.indices, pat.indptr), shape=(pat.n, pat.n))
        return (float(energy), grad, K) + extra

    # ---------------------------------------------------------------- degrees of freedom
    def node_dofs(self, nodes, component=None):
        """Displacement dof indices of ``nodes`` (component 0 = x, 1 = y, None = both)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        if component is None:
            return (2 * nodes[:, None] + np.arange(2)).ravel()
        return 2 * nodes + int(component)

    def nodes_where(self, predicate):
        """Nodes whose reference position (x, y) satisfies ``predicate(x, y)`` (vectorised)."""
        x, y = self.node_positions.T
        return np.nonzero(predicate(x, y))[0]

    def boundary_nodes(self, name):
        """Nodes on the named boundary facets (``top``, ``bottom``, ``left``, ``right``)."""
        return np.unique(self.basis.get_dofs(self.mesh.boundaries[name]).flatten())

    def periodic_node_pairs(self):
        """(right, left) node pairs at the same height on x = L and x = 0."""
        right, left = self.boundary_nodes("right"), self.boundary_nodes("left")
        yr, yl = self.node_positions[right, 1], self.node_positions[left, 1]
        right, left = right[np.argsort(yr)], left[np.argsort(yl)]
        if len(right) != len(left) or not np.allclose(np.sort(yr), np.sort(yl), atol=1e-9 * self.body.H):
            raise ValueError("left and right boundary nodes do not match: the mesh is not periodic in x")
        return right, left

    # ---------------------------------------------------------------- loads and output
    def surface_load(self, boundary, traction):
        """Consistent nodal forces f (length n_u) of a dead nominal traction on a boundary:
        f_ak = int t_k(X) phi_a ds; ``traction(x, y) -> (t_x, t_y)`` (force per reference length)."""
        fb = FacetBasis(self.mesh, self.basis.elem, facets=self.mesh.boundaries[boundary],
                        intorder=2 * self.degree + 4)
        f = np.zeros(self.n_u)
        for k in range(2):
            @LinearForm
            def component(v, w, k=k):
                return traction(w.x[0], w.x[1])[k] * v
            f[k::2] = asm(component, fb)
        return f

    def cauchy_stress(self, u, p=None):
        """Cauchy stress sigma = P F^T / J at the quadrature points, shape (E, Q, 2, 2)."""
        out = []
        for e in self._chunks():
            F = self.deformation_gradient(u, e)
            p_q = self.pressure_at_quadrature(p, e) if self.mixed else None
            P = self._integrand(F, p_q, e, order=1).P.reshape(F.shape)
            out.append(np.einsum("eqik,eqjk->eqij", P, F) / self.jacobian(F)[..., None, None])
        return np.concatenate(out)

    def element_average(self, field_q):
        """Area average over each element of a quadrature field (E, Q, ...)."""
        w = self.w.reshape(self.w.shape + (1,) * (field_q.ndim - 2))
        return np.sum(w * field_q, axis=1) / np.sum(self.w, axis=1).reshape((-1,) + (1,) * (field_q.ndim - 2))
