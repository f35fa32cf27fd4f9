"""The MPI world a LAMMPS run shares when it runs on several ranks (`mpiexec -n N python ...`).

Every rank runs the same Python code and LAMMPS splits the atoms over MPI_COMM_WORLD. Whatever
the Python side decides from data only one rank has (LAMMPS writes its log on rank 0 only) must be
broadcast, or the ranks take different branches and hang in the next collective call. This module
gives the few MPI calls that needs, through mpi4py on the MPI liblammps.so is linked against, the
mpich wheel's ``libmpi.so.12``. mpi4py's PyPI wheel chooses its MPI when ``mpi4py.MPI`` is first
imported, taking the one already in the process if there is one, so that library is loaded first
(`lammps_library.ensure_mpi_loaded`): mpi4py's MPI_COMM_WORLD is then LAMMPS's (tests/test_mpi.py
checks one libmpi in the process and LAMMPS's communicator identical to it). That first import
initialises MPI, so it is made on first use, not when this module is imported.

On one process (no mpiexec) MPI runs as a singleton: rank 0 of 1, and every call is a no-op.

A rank that leaves without MPI_Finalize counts as failed for MPICH's launcher (hydra), which then
kills the others with SIGKILL: a rank with nothing left to do would end rank 0 while it still
writes the record. So every rank of a world of several finalizes at exit, which waits for the
others, or, leaving on an uncaught exception, ends them all (`_finalize`). That is not left to
mpi4py's own finalization at exit: it finalizes only an MPI that its import initialised (a rank of
a world another library initialised leaves without MPI_Finalize), and after an uncaught exception
it finalizes as after a normal end, so a rank waiting for the failed one in a collective call
waits for ever.
"""
from __future__ import annotations

import atexit
import os
import sys
import time

import numpy as np

from .lammps_library import ensure_mpi_loaded

_finalize_registered = False


def _world():
    """mpi4py's MPI_COMM_WORLD on the MPI LAMMPS runs on, initialised (LAMMPS would initialise it
    on its first instance anyway), with `_finalize` registered to run at exit."""
    global _finalize_registered
    ensure_mpi_loaded()
    from mpi4py import MPI  # the first import initialises MPI
    if not _finalize_registered:
        atexit.register(_finalize)
        _finalize_registered = True
    return MPI.COMM_WORLD


def _finalize():
    """At exit of a rank of a world of several (see the module docstring): MPI_Finalize, which
    waits for the other ranks, after a normal end; after an uncaught exception (the interpreter
    has printed it) `abort`, since the others may be waiting for this rank in a collective call.
    A singleton needs neither and is left alone."""
    from mpi4py import MPI
    if MPI.Is_finalized() or size() == 1:
        return
    if getattr(sys, "last_value", None) is not None:
        abort(1)
    MPI.Finalize()


def rank() -> int:
    return _world().Get_rank()


def size() -> int:
    return _world().Get_size()


def bcast_object(obj, root=0):
    """`obj` of rank `root` on every rank (pickled: all ranks run the same program)."""
    if size() == 1:
        return obj
    return _world().bcast(obj, root=root)


def bcast_array(a, root=0) -> np.ndarray:
    """A float64 array of rank `root` on every rank, bit for bit (shape taken from every rank's
    own `a`, which must agree)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    if size() == 1:
        return a
    out = a.copy()
    _world().Bcast(out, root=root)
    return out


#: seconds a rank waits between flushing its output and ending the world: MPICH's launcher
#: forwards each rank's output on its own and drops what has not reached it when MPI_Abort tears
#: the world down, and a failing rank's own message is then lost
ABORT_GRACE_S = 1.0


def abort(code: int) -> None:
    """End every rank (a rank stuck in a collective call cannot be ended any other way), after
    `ABORT_GRACE_S` for this rank's last output to reach the launcher."""
    sys.stdout.flush()
    sys.stderr.flush()
    time.sleep(ABORT_GRACE_S)
    _world().Abort(int(code))
    os._exit(int(code))  # seen: MPI_Abort returning on a rank the launcher is already ending
