"""The FEM's one factorisation with inertia: sparse LU of a symmetric (possibly indefinite)
matrix by SuperLU with diagonal pivoting, an LDL^T in disguise, whose negative pivots count the
negative eigenvalues (Sylvester's law of inertia).

SuperLU in symmetric mode pivots on the diagonal whenever it can; if it had to pivot off it
(``perm_r != perm_c``), the pivots no longer give the inertia and the count is None, and a
partial-pivoting LU is returned for the solves. A fill-reducing permutation computed once can be
passed in (``perm``): the matrix is then factorised as P A P^T in its natural order and the
returned factorisation solves with A (`Permuted`).
"""
from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import splu

__all__ = ["Permuted", "symmetric_lu"]


class Permuted:
    """A factorisation of P A P^T that solves with A."""

    def __init__(self, lu, perm):
        self.lu, self.perm = lu, perm
        self.inverse = np.empty_like(perm)
        self.inverse[perm] = np.arange(len(perm))

    def solve(self, b):
        return self.lu.solve(b[self.perm])[self.inverse]


def symmetric_lu(A, permc_spec="MMD_AT_PLUS_A"):
    """(lu, negative_pivots) of the symmetric CSC matrix A (module docstring): ``negative_pivots()``
    is the number of negative eigenvalues of A, computed on demand (it copies U), or None where
    SuperLU pivoted off the diagonal."""
    A = A.tocsc()
    lu = splu(A, permc_spec=permc_spec, diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return splu(A, permc_spec=permc_spec), lambda: None
    cache = []

    def negative_pivots():
        if not cache:
            cache.append(int(np.count_nonzero(lu.U.diagonal() < 0)))
        return cache[0]
    return lu, negative_pivots
