"""Where a run writes the files a user opens in ParaView or OVITO (VTU of the FEM, LAMMPS dumps of
the lattice), when asked to (`fem-vs-lattice run ... --artefacts [DIR]`).

The request is not a parameter of the scene: it does not change the result and is not part of the
run's cache key. A runner asks `path(name)` for each headline state it can write (or `folder()`, for
a solver that names its own files); the answer is None when no artefacts were requested (write
nothing), else the file (folder) to write to. On several MPI
ranks every rank gets the same path: LAMMPS's `write_dump` is collective and writes on rank 0.
"""
from __future__ import annotations

import contextlib
import os

#: `--artefacts` without a folder: artefacts/runs/<scene>-<solver>/ in the repository (ignored)
DEFAULT_ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                             "artefacts", "runs"))

_folder: str | None = None


def default_folder(scene, solver) -> str:
    return os.path.join(DEFAULT_ROOT, f"{scene}-{solver}")


@contextlib.contextmanager
def writing_to(folder):
    """Runs inside this block write their artefacts into `folder` (created); None: no artefacts."""
    global _folder
    previous = _folder
    if folder is not None:
        folder = os.path.abspath(folder)
        os.makedirs(folder, exist_ok=True)
    _folder = folder
    try:
        yield folder
    finally:
        _folder = previous


def folder() -> str | None:
    """The requested folder (for a solver that names its own files), or None."""
    return _folder


def path(name) -> str | None:
    """The file `name` (e.g. "jkr-lattice.dump", "wrinkle-fem-final.vtu") in the requested folder,
    or None when the current run writes no artefacts."""
    if _folder is None:
        return None
    if os.path.basename(name) != name or not name:
        raise ValueError(f"artefact name must be a plain file name, got {name!r}")
    return os.path.join(_folder, name)
