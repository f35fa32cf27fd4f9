"""The MPI world a LAMMPS run shares when it runs on several ranks (`mpiexec -n N python ...`).

Every rank runs the same Python code and LAMMPS splits the atoms over MPI_COMM_WORLD. Whatever
the Python side decides from data only one rank has (LAMMPS writes its log on rank 0 only) must be
broadcast, or the ranks take different branches and hang in the next collective call. This module
gives the few MPI calls that needs, through ctypes on the mpich wheel's own ``libmpi.so.12`` (the
MPI liblammps.so is linked against), so no mpi4py is required. The constants are MPICH's ABI
(``mpi.h`` of the wheel: ``MPI_Comm`` and ``MPI_Datatype`` are ints).

On one process (no mpiexec) MPI runs as a singleton: rank 0 of 1, and every call is a no-op.

A rank that leaves without MPI_Finalize counts as failed for MPICH's launcher (hydra), which then
kills the others with SIGKILL: a rank with nothing left to do would end rank 0 while it still
writes the record. So every rank of a world of several finalizes at exit, which waits for the
others, or, leaving on an uncaught exception, ends them all (`_finalize`).
"""
from __future__ import annotations

import atexit
import ctypes
import os
import pickle
import sys

import numpy as np

from .lammps_library import libmpi

_COMM_WORLD = 0x44000000  # MPI_COMM_WORLD
_BYTE = 0x4C00010D        # MPI_BYTE
_LONG_LONG = 0x4C000809   # MPI_LONG_LONG_INT


_finalize_registered = False


def _mpi():
    """libmpi, initialised (LAMMPS would initialise it on its first instance anyway), with
    `_finalize` registered to run at exit."""
    global _finalize_registered
    lib = libmpi()
    flag = ctypes.c_int(0)
    lib.MPI_Initialized(ctypes.byref(flag))
    if not flag.value:
        lib.MPI_Init(None, None)
    if not _finalize_registered:
        atexit.register(_finalize)
        _finalize_registered = True
    return lib


def _finalize():
    """At exit of a rank of a world of several (see the module docstring): MPI_Finalize, which
    waits for the other ranks, after a normal end; after an uncaught exception (the interpreter
    has printed it) `abort`, since the others may be waiting for this rank in a collective call.
    A singleton needs neither and is left alone."""
    lib = libmpi()
    finalized = ctypes.c_int(0)
    lib.MPI_Finalized(ctypes.byref(finalized))
    if finalized.value or size() == 1:
        return
    if getattr(sys, "last_value", None) is not None:
        abort(1)
    lib.MPI_Finalize()


def rank() -> int:
    value = ctypes.c_int(0)
    _mpi().MPI_Comm_rank(_COMM_WORLD, ctypes.byref(value))
    return value.value


def size() -> int:
    value = ctypes.c_int(1)
    _mpi().MPI_Comm_size(_COMM_WORLD, ctypes.byref(value))
    return value.value


def bcast_object(obj, root=0):
    """`obj` of rank `root` on every rank (pickled: all ranks run the same program)."""
    if size() == 1:
        return obj
    lib = _mpi()
    data = pickle.dumps(obj) if rank() == root else b""
    length = ctypes.c_longlong(len(data))
    lib.MPI_Bcast(ctypes.byref(length), 1, _LONG_LONG, root, _COMM_WORLD)
    buffer = ctypes.create_string_buffer(data, length.value) if data else ctypes.create_string_buffer(length.value)
    lib.MPI_Bcast(buffer, length.value, _BYTE, root, _COMM_WORLD)
    return pickle.loads(buffer.raw[:length.value])


def bcast_array(a, root=0) -> np.ndarray:
    """A float64 array of rank `root` on every rank, bit for bit (shape taken from every rank's
    own `a`, which must agree)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    if size() == 1:
        return a
    out = a.copy()
    _mpi().MPI_Bcast(out.ctypes.data_as(ctypes.c_void_p), out.nbytes, _BYTE, root, _COMM_WORLD)
    return out


def abort(code: int) -> None:
    """End every rank (a rank stuck in a collective call cannot be ended any other way)."""
    sys.stdout.flush()
    sys.stderr.flush()
    _mpi().MPI_Abort(_COMM_WORLD, int(code))
    os._exit(int(code))  # seen: MPI_Abort returning on a rank the launcher is already ending
