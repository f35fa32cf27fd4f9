"""Hanging nodes of a graded lattice eliminated from the unknowns: x = T q.

A hanging node's position is the interpolation of its two masters' (`builders.Ties`). The unknowns
q are the free dofs of all other nodes; the full increment of positions is T dq, with T the
identity on those dofs and the tie weights on a hanging node's rows. The energy of the tied
lattice as a function of q is E(x(q)), so its forces are T^T f and its Hessian T^T K T (exact:
x is linear in q). On a lattice without ties T only selects the free dofs: `Reduction` then
indexes (T^T f = f[free], T^T K T = K[free][:, free]), which keeps the matrices' stored pattern
and so the factorisations' orderings of the uniform lattice as they were (a sparse product drops
stored zeros and changes them).

LAMMPS's own minimisers move every atom along its own force and cannot keep these ties, so a tied
lattice is minimised by `newton_min` alone.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .builders import Lattice


def has_ties(lattice: Lattice) -> bool:
    return lattice.ties is not None and len(lattice.ties.hanging) > 0


def hanging_dofs(lattice: Lattice) -> np.ndarray:
    """Indices into the (2n,) position vector of the hanging nodes' dofs (empty without ties)."""
    if not has_ties(lattice):
        return np.zeros(0, dtype=np.int64)
    return (2 * lattice.ties.hanging[:, None] + np.arange(2)).ravel()


def tie_matrix(lattice: Lattice, free) -> sp.csr_matrix:
    """Sparse (2n, len(free)) T: the increment T dq of all positions from increments dq of the
    dofs `free` (in that order). `free` must not hold a hanging dof; a master that is not in
    `free` (held) moves its hanging node by nothing."""
    free = np.asarray(free, dtype=np.int64)
    n_dofs = 2 * lattice.n_atoms
    hanging = hanging_dofs(lattice)
    if np.intersect1d(free, hanging).size:
        raise ValueError("a hanging node's dof cannot be an unknown: it follows its masters")
    rows, cols, vals = [free], [np.arange(len(free))], [np.ones(len(free))]
    if len(hanging):
        column = np.full(n_dofs, -1)
        column[free] = np.arange(len(free))
        t = lattice.ties
        for j in (0, 1):
            master_dofs = (2 * t.masters[:, j, None] + np.arange(2)).ravel()
            keep = column[master_dofs] >= 0
            rows.append(hanging[keep])
            cols.append(column[master_dofs][keep])
            vals.append(np.repeat(t.weights[:, j], 2)[keep])
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n_dofs, len(free)))


def tie_positions(lattice: Lattice, x, box_length=None) -> np.ndarray:
    """Positions x (n, 2) with every hanging node moved onto its masters' interpolation; in a
    periodic x the second master is taken at its image nearest the first."""
    x = np.array(x, dtype=float)
    if not has_ties(lattice):
        return x
    t = lattice.ties
    first = x[t.masters[:, 0]]
    d = x[t.masters[:, 1]] - first
    if lattice.periodic_x:
        length = box_length or lattice.box[0][1] - lattice.box[0][0]
        d[:, 0] -= length * np.round(d[:, 0] / length)
    x[t.hanging] = first + t.weights[:, 1, None] * d
    return x


class Reduction:
    """The unknowns `free` of a minimisation or a stability analysis (no hanging dof among them):
    increments of positions from theirs, and forces and Hessians reduced to them."""

    def __init__(self, lattice: Lattice, free):
        self.free = np.asarray(free, dtype=np.int64)
        self.n_dofs = 2 * lattice.n_atoms
        self.T = tie_matrix(lattice, self.free) if has_ties(lattice) else None
        self._Tt = None if self.T is None else self.T.T.tocsr()

    def expand(self, dq) -> np.ndarray:
        """(2n,) increment of all positions from the unknowns' increments dq."""
        if self.T is None:
            full = np.zeros(self.n_dofs)
            full[self.free] = dq
            return full
        return self.T @ dq

    def force(self, f) -> np.ndarray:
        """T^T f of the (2n,) (or (n, 2)) forces f."""
        f = np.asarray(f).ravel()
        return f[self.free] if self.T is None else self._Tt @ f

    def matrix(self, K) -> sp.csc_matrix:
        """T^T K T of a sparse (2n, 2n) K."""
        K = K.tocsr()
        if self.T is None:
            return K[self.free][:, self.free].tocsc()
        return (self._Tt @ K @ self.T).tocsc()
