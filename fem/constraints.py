r"""Dirichlet and periodic conditions as one affine map of the displacement unknowns.

.. math::

    u = S\,z + g(t),

where ``z`` are the free unknowns, ``S`` has one 1 per row at most (a free dof maps to itself,
a tied dof ``u_s = u_m + c(t)`` to its master's column, a fixed dof to no column) and ``g(t)``
holds the prescribed values and the tie offsets. ``t`` is the load parameter. A periodic box
of length ``L`` shrunk to ``stretch(t) L`` is the tie ``u_x(L, y) = u_x(0, y) + (stretch(t) - 1) L``.

Reduced gradient and Hessian are ``S^T g`` and ``S^T K S``; since S is a 0/1 selection with
one entry per row, both are formed by index maps (:attr:`Constraints.dof_map`).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["Constraints"]


def _as_function(value, n):
    if callable(value):
        return lambda t: np.broadcast_to(np.asarray(value(t), dtype=float), (n,))
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    return lambda t: arr


class Constraints:
    """Prescribed and tied displacement dofs of a body with ``n_u`` displacement dofs.

    ``fix(dofs, value)``           u[dofs] = value(t)        (value: number, array or callable t -> array)
    ``tie(slaves, masters, offset)`` u[slaves] = u[masters] + offset(t)

    Fixed values are given as the full value at load parameter t (e.g. ``lambda t: t * d``).
    Fixing a dof twice, or fixing/tying a slave, is refused.
    """

    def __init__(self, n_u):
        self.n_u = int(n_u)
        self._fixed = []      # (dofs, value(t))
        self._ties = []       # (slaves, masters, offset(t))
        self._compiled = None

    def fix(self, dofs, value=0.0):
        dofs = np.atleast_1d(np.asarray(dofs, dtype=np.int64))
        if dofs.size and (dofs.min() < 0 or dofs.max() >= self.n_u):
            raise ValueError(f"dof index out of range [0, {self.n_u})")
        self._fixed.append((dofs, _as_function(value, len(dofs))))
        self._compiled = None
        return self

    def tie(self, slaves, masters, offset=0.0):
        slaves = np.atleast_1d(np.asarray(slaves, dtype=np.int64))
        masters = np.atleast_1d(np.asarray(masters, dtype=np.int64))
        if slaves.shape != masters.shape:
            raise ValueError("tie needs as many masters as slaves")
        if np.any(slaves == masters):
            raise ValueError("a dof cannot be tied to itself")
        self._ties.append((slaves, masters, _as_function(offset, len(slaves))))
        self._compiled = None
        return self

    # ------------------------------------------------------------------ compiled map
    def _compile(self):
        if self._compiled is not None:
            return self._compiled
        n = self.n_u
        status = np.zeros(n, dtype=np.int8)          # 0 free, 1 fixed, 2 tied
        for dofs, _ in self._fixed:
            if np.any(status[dofs] != 0) or len(np.unique(dofs)) != len(dofs):
                raise ValueError("a dof is fixed twice")
            status[dofs] = 1
        master = np.arange(n)
        for slaves, masters, _ in self._ties:
            if np.any(status[slaves] != 0) or len(np.unique(slaves)) != len(slaves):
                bad = slaves[status[slaves] != 0][:5]
                raise ValueError(f"tied (slave) dofs {bad.tolist()} are also fixed or tied twice: "
                                 "fix the master side only, slaves follow their masters")
            status[slaves] = 2
            master[slaves] = masters
        # resolve chains slave -> master -> ... -> root (free or fixed)
        root = master.copy()
        for _ in range(8):
            nxt = master[root]
            if np.array_equal(nxt, root):
                break
            root = nxt
        else:
            raise ValueError("tie chains are cyclic or too long")
        free = np.nonzero(status == 0)[0]
        free_index = np.full(n, -1, dtype=np.int64)
        free_index[free] = np.arange(len(free))
        dof_map = free_index[root]                    # tied dofs share their root's unknown
        self._compiled = dict(dof_map=dof_map, free=free, root=root, status=status)
        return self._compiled

    @property
    def dof_map(self):
        """For every displacement dof: its free unknown's index, or -1 (prescribed)."""
        return self._compile()["dof_map"]

    @property
    def n_free(self):
        return len(self._compile()["free"])

    @property
    def free_dofs(self):
        """A representative displacement dof of every free unknown (u[free_dofs] = z)."""
        return self._compile()["free"]

    @property
    def constrained_dofs(self):
        return np.nonzero(self._compile()["status"] != 0)[0]

    def prescribed(self, t):
        """g(t): prescribed values on fixed dofs, accumulated tie offsets on tied ones."""
        c = self._compile()
        g = np.zeros(self.n_u)
        for dofs, value in self._fixed:
            g[dofs] = value(t)
        offset = np.zeros(self.n_u)
        master = np.arange(self.n_u)
        for slaves, masters, off in self._ties:
            offset[slaves] = off(t)
            master[slaves] = masters
        tied = c["status"] == 2
        for _ in range(8):      # u_s = u_m + c_s, substituted along chains (depth <= 8)
            g[tied] = g[master[tied]] + offset[tied]
        return g

    def expand(self, z, t):
        """u = S z + g(t)."""
        m = self.dof_map
        u = self.prescribed(t)
        has = m >= 0
        u[has] += z[m[has]]
        return u

    def restrict(self, u):
        """z from a full u (the value at each free unknown's representative dof)."""
        return u[self.free_dofs].copy()

    def selection_matrix(self):
        """S as a sparse (n_u x n_free) matrix, for reducing extra Hessians: S^T H S."""
        m = self.dof_map
        rows = np.nonzero(m >= 0)[0]
        return sp.csr_matrix((np.ones(len(rows)), (rows, m[rows])), shape=(self.n_u, self.n_free))

    def reduce_vector(self, g_full):
        """S^T g for a full displacement-space vector."""
        m = self.dof_map
        keep = m >= 0
        return np.bincount(m[keep], weights=g_full[keep], minlength=self.n_free)
