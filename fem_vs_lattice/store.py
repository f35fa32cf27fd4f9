"""The one cache root of the project's results, and how its entries are read and written.

Root: ``$FEM_VS_LATTICE_RUNS`` if set, else ``cache/runs`` at the repository root (ignored by
git). Run records (`cache`) lie directly in it, as they always have: a folder that users point
the variable at stays a folder of run records. Every other result cache is a named subfolder
(`folder`): :data:`PATHS` (each path of the ``pulloff`` scene, JSON, and beside it the
checkpoint of an unfinished FEM path, ``*.checkpoint``), :data:`FEM_CELLS` (the FEM's compressed
cells, `fem.pulloff`) and :data:`LATTICE_CELLS` (the lattice's, `cached_arrays`). So workers
pointed at one shared folder share every cache, and the variable moves them all. `fem` and
`lattice` know no root: they are handed their folders. (The LAMMPS plugin build,
`lattice.plugin_build`, is a build cache of its own, not a result.)

Every entry is written atomically (`fem.files.write_atomic`) and read without unpickling (JSON,
or ``.npz`` of plain arrays read with ``allow_pickle=False``). One that cannot be read, or is
not what its name says, is named on stderr with the reason (`fem.files.say_unreadable`),
recomputed and replaced: a damaged entry costs its recomputation, never a failed run.
"""
from __future__ import annotations

import hashlib
import json
import os

from fem.files import READ_ERRORS, Unreadable, read_npz, say_unreadable, write_npz

from .results import read_json, write_json

_ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

#: subfolders of the root, one per cache
PATHS = "pulloff-paths"
FEM_CELLS = "pulloff-fem-cells"
LATTICE_CELLS = "pulloff-lattice-cells"


def root() -> str:
    """The cache root (module docstring), read from the environment at each call."""
    return os.environ.get("FEM_VS_LATTICE_RUNS", os.path.join(_ROOT, "cache", "runs"))


def folder(name) -> str:
    """The subfolder ``name`` (:data:`PATHS`, :data:`FEM_CELLS`, :data:`LATTICE_CELLS`) of the root."""
    return os.path.join(root(), name)


def lookup(path, is_current):
    """The JSON record at `path` if it can be read and `is_current(record)` holds, else None; a
    file that is there but unreadable or not current is named on stderr (it will be
    recomputed)."""
    if not os.path.exists(path):
        return None
    try:
        record = read_json(path)
    except READ_ERRORS as exc:
        say_unreadable(path, f"{type(exc).__name__}: {exc}")
        return None
    if isinstance(record, dict) and is_current(record):
        return record
    say_unreadable(path, "not the record its name says: other parameters or code version")
    return None


def cached(path, is_current, compute, reuse=True):
    """(record, from_cache): the JSON record at `path` if it can be read and `is_current(record)`
    holds (and `reuse`, `lookup`), else `compute()`'s record, written there atomically."""
    record = lookup(path, is_current) if reuse else None
    if record is not None:
        return record, True
    record = compute()
    write_json(path, record)
    return record, False


def cached_arrays(where, prefix, params, compute, check=None):
    """(arrays, from_cache): the arrays that ``compute()`` returns (a dict of plain arrays and
    numbers) for the JSON-ready ``params``, stored in the folder ``where`` (None: not cached) as
    ``<prefix>-<hash of params>.npz`` with the params beside them. A stored file is taken only if
    it holds these params and ``check(arrays)`` (raising `fem.files.Unreadable` for wrong
    shapes) passes."""
    if where is None:
        return compute(), False
    text = json.dumps(params, sort_keys=True)
    path = os.path.join(os.fspath(where), f"{prefix}-{hashlib.sha256(text.encode()).hexdigest()[:20]}.npz")
    if os.path.exists(path):
        try:
            arrays = read_npz(path, ("params",))
            try:
                same = json.loads(str(arrays.pop("params"))) == params
            except READ_ERRORS as exc:
                raise Unreadable(f"params: {type(exc).__name__}: {exc}") from None
            if not same:
                raise Unreadable("it holds other params")
            if check is not None:
                check(arrays)
            return arrays, True
        except Unreadable as exc:
            say_unreadable(path, exc)
    arrays = compute()
    write_npz(path, params=text, **arrays)
    return arrays, False
