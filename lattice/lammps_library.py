"""The one place the project creates LAMMPS instances.

`new_lammps()` returns a ``lammps.lammps`` object from the PyPI wheel with

* the mpich wheel's ``libmpi.so.12`` found without LD_LIBRARY_PATH (it is dlopen'ed with
  RTLD_GLOBAL before liblammps.so, which then resolves its dependency by soname);
* ``improper_style neohookean`` available (auto-loaded through the ``lammps.plugins`` entry
  point / LAMMPS_PLUGIN_PATH; loaded explicitly if that did not happen).

Errors. The wheel is built with C++ exceptions, so a LAMMPS error inside ``lmp.command(...)``
(``file``, ``commands_list``, ``commands_string``) raises a Python exception whose text is
LAMMPS' error message, e.g. for an inverted element::

    Exception: ERROR: Improper neohookean: element with atoms 5 9 8 6 has
    non-positive area -0.25 (inverted) on step 0; ... (../improper_neohookean.cpp:NNN)

Errors raised with ``error->all`` (bad input; the inverted element, which the plugin reports on
every rank) and, in a serial run, ``error->one`` arrive as a plain ``Exception``. With more than
one MPI rank an ``error->one`` arrives as ``lammps.MPIAbortException`` (a subclass of
``Exception``) on the rank that hit it, and the other ranks are stuck in communication: the
caller must then ``MPI_Abort``. So catch ``Exception`` (see `LAMMPS_ERRORS`) and, for
``MPIAbortException``, abort. After an error inside ``run``/``minimize`` the instance's state is the half-finished
step: discard it (``lmp.close()``) rather than continue.
"""
from __future__ import annotations

import ctypes
import os

from lattice import plugin_build
from lattice.plugin_build import lammps_version_string  # re-exported

__all__ = ["new_lammps", "lammps_version_string", "ensure_mpi_loaded", "LAMMPS_ERRORS",
           "DEFAULT_CMDARGS"]

DEFAULT_CMDARGS = ("-log", "none", "-screen", "none", "-nocite")

# what callers should catch around lmp.command()/file(): LAMMPS errors surface as Exception
# (MPIAbortException, raised for error->one on a multi-rank run, is a subclass of it)
LAMMPS_ERRORS = (Exception,)

_libmpi_handle = None


def ensure_mpi_loaded() -> None:
    """dlopen the mpich wheel's libmpi.so.12 globally (once) so liblammps.so can be loaded and
    mpi4py, which takes the MPI already in the process, takes this one (`mpi_world`)."""
    global _libmpi_handle
    if _libmpi_handle is not None:
        return
    path = plugin_build.libmpi_path()
    if path is None:
        # no mpich wheel: rely on the system loader (LD_LIBRARY_PATH / ld.so.cache)
        _libmpi_handle = False
        return
    _libmpi_handle = ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)


def new_lammps(cmdargs=None, comm=None):
    """Create a LAMMPS instance with the neohookean improper style available.

    cmdargs: LAMMPS command-line arguments (default ``-log none -screen none -nocite``);
    comm: an mpi4py communicator or None. Returns a ``lammps.lammps`` object.
    """
    ensure_mpi_loaded()
    # building/locating the plugin first makes a compile error surface here with the
    # compiler output, and gives the directory for the explicit fallback load below
    plugin_dir = plugin_build.plugin_directory()
    import lammps  # the wheel's import adds plugin_dir to LAMMPS_PLUGIN_PATH via the entry point

    if cmdargs is None:
        cmdargs = list(DEFAULT_CMDARGS)
    lmp = lammps.lammps(cmdargs=list(cmdargs), comm=comm)
    if not lmp.has_style("improper", "neohookean"):
        lmp.command(f"plugin load {os.path.join(plugin_dir, plugin_build.PLUGIN_FILENAME)}")
        if not lmp.has_style("improper", "neohookean"):
            lmp.close()
            raise RuntimeError(
                f"improper style neohookean is not available after loading the plugin from "
                f"{plugin_dir} (LAMMPS prints the reason only to its screen/log output)"
            )
    return lmp
