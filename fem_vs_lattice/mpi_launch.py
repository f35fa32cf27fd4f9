"""`run --np N`: the command line relaunched under the mpich wheel's `mpiexec` on N ranks.

Every rank runs the same scene code; LAMMPS splits the atoms over MPI_COMM_WORLD and the engine
keeps the ranks in step (`lattice.mpi_world`). Only rank 0 prints and writes files. The child
processes know they are ranks of a relaunch by `RANKS_ENV` (the rank count asked for), so they
do not relaunch again.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from importlib import metadata

from fem_vs_lattice.scenes.base import SceneError

RANKS_ENV = "FEM_VS_LATTICE_MPI_RANKS"

#: defaults for the ranks (a user's own setting wins): one BLAS thread per rank, whose threads
#: would compete with the other ranks for the cores; and MPICH's progress throttle (a usleep after
#: 4096 idle polls). Without it a rank waiting in a collective call spins, and on a machine shared
#: with other jobs the rank it waits for may not get a core, and a run on 2 ranks then takes many
#: times as long as on one (tests/test_mpi.py runs its relaxations under this setting).
_RANK_DEFAULTS = {**{k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")},
                  "MPIR_CVAR_CH4_PROGRESS_THROTTLE": "1"}


def available_cores() -> int:
    return len(os.sched_getaffinity(0))


def check_ranks(n) -> int:
    cores = available_cores()
    if not isinstance(n, int) or not 1 <= n <= cores:
        raise SceneError(f"--np must be a whole number of MPI ranks from 1 to {cores} (the cores "
                         f"this process may use), got {n!r}")
    return n


def mpiexec_path() -> str:
    """The mpich wheel's launcher (hydra), the one that matches the libmpi LAMMPS is linked to."""
    beside = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    if os.access(beside, os.X_OK):
        return beside
    try:
        for f in metadata.distribution("mpich").files or ():
            if f.name == "mpiexec":
                return str(f.locate())
    except metadata.PackageNotFoundError:
        pass
    raise SceneError("--np needs the mpich wheel's mpiexec (pip install mpich); not found next to "
                     f"{sys.executable} nor in the mpich distribution")


def relaunch(argv, n, module="fem_vs_lattice") -> int:
    """Run `python -m module argv` (the command line by default) on n ranks; returns the
    launcher's exit code. The launcher runs in a process group of its own, which this process
    ends as a whole when it is interrupted (Ctrl-C) or terminated (SIGTERM, turned into the
    same interruption): mpiexec and its ranks do not outlive the command that started them."""
    env = {**_RANK_DEFAULTS, **os.environ, RANKS_ENV: str(n)}
    cmd = [mpiexec_path(), "-n", str(n), sys.executable, "-m", module, *argv]
    proc = subprocess.Popen(cmd, env=env, start_new_session=True)
    previous = signal.signal(signal.SIGTERM, _interrupted)
    try:
        return proc.wait()
    except BaseException:
        _end_group(proc)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)


def _interrupted(signum, frame):
    raise KeyboardInterrupt


def _end_group(proc, grace=5.0):
    """SIGTERM to the launcher's process group, SIGKILL if it is still there after ``grace`` s."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(grace)
    except ProcessLookupError:
        return
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def relaunched_ranks() -> int | None:
    """The rank count of the relaunch this process is a rank of, else None."""
    value = os.environ.get(RANKS_ENV)
    return int(value) if value else None
