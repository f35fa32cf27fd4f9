"""The lattice's one factorisation with inertia: SuperLU of a symmetric Hessian with diagonal
pivots (an LDL^T in disguise), whose negative pivots count its negative eigenvalues (Sylvester's
law of inertia). `fem.linalg` is the FEM's; the two solver packages may not import each other.

If SuperLU had to pivot off the diagonal (``perm_r != perm_c``) the pivots do not give the
inertia and the count is None. On several MPI ranks the count is rank 0's on every rank: it
steers loops that every rank must take alike, and each rank's own factorisation may round
differently.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from . import mpi_world

__all__ = ["symmetric_lu"]


def symmetric_lu(K, natural=False):
    """(lu, negative pivot count or None) of the symmetric CSC matrix K (module docstring).
    ``natural``: K's unknowns are already in a fill-reducing order (the caller listed them in
    one, e.g. a nested dissection of the lattice), else SuperLU's minimum degree of A^T + A."""
    lu = spla.splu(K, permc_spec="NATURAL" if natural else "MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options={"SymmetricMode": True})
    count = None
    if np.array_equal(lu.perm_r, lu.perm_c):
        count = int(np.count_nonzero(lu.U.diagonal() < 0))
    return lu, mpi_world.bcast_object(count)
