"""The one cache root of the project's results, and how its entries are read and written.

Root: ``$FEM_VS_LATTICE_RUNS`` if set, else ``cache/runs`` at the repository root (ignored by
git). Run records (`cache`) lie directly in it, as they always have: a folder that users point
the variable at stays a folder of run records. Every other result cache is a named subfolder
(`folder`): :data:`PATHS` (each path of the ``pulloff`` scene, JSON, and beside it the
checkpoint of an unfinished path, ``*.checkpoint``), :data:`CHECKPOINTS` (those of the other
scenes' long paths, `checkpoint_file`), :data:`FEM_CELLS` (the FEM's compressed
cells, `fem.pulloff`) and :data:`LATTICE_CELLS` (the lattice's, `cached_arrays`). So workers
pointed at one shared folder share every cache, and the variable moves them all. `fem` and
`lattice` know no root: they are handed their folders. (The LAMMPS plugin build,
`lattice.plugin_build`, is a build cache of its own, not a result.)

Every entry is written atomically (`fem.files.write_atomic`) and read without unpickling (JSON,
or ``.npz`` of plain arrays read with ``allow_pickle=False``). One that cannot be read, or is
not what its name says, is named on stderr with the reason (`fem.files.say_unreadable`),
recomputed and replaced: a damaged entry costs its recomputation, never a failed run.

Run records are keyed (`run_key`) by sha256 of (scene, solver, every resolved parameter, the
solver's code version). The code version (`code_version`) hashes the code a run of that solver
executes (its package, the LAMMPS plugin, the physics, path and scene modules) and the versions
of the numerical libraries, so a record made by other code is never taken for a current one;
Python files are hashed as parsed code without their docstrings (`code_text`; comments never
reach the parser), so an edit of the documentation keeps the cache.
"""
from __future__ import annotations

import ast
import functools
import glob
import hashlib
import json
import os
from importlib import metadata

from fem.files import READ_ERRORS, Unreadable, read_npz, say_unreadable, write_npz

from fem_vs_lattice.results import REPOSITORY, read_json, write_json

_HERE = os.path.dirname(os.path.abspath(__file__))

#: subfolders of the root, one per cache
PATHS = "pulloff-paths"
CHECKPOINTS = "checkpoints"
FEM_CELLS = "pulloff-fem-cells"
LATTICE_CELLS = "pulloff-lattice-cells"


def root() -> str:
    """The cache root (module docstring), read from the environment at each call."""
    return os.environ.get("FEM_VS_LATTICE_RUNS", os.path.join(REPOSITORY, "cache", "runs"))


def folder(name) -> str:
    """The subfolder ``name`` (:data:`PATHS`, :data:`CHECKPOINTS`, :data:`FEM_CELLS`,
    :data:`LATTICE_CELLS`) of the root."""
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
    path = os.path.join(os.fspath(where), f"{prefix}-{key_of(params)}.npz")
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
    write_npz(path, params=json.dumps(params, sort_keys=True), **arrays)
    return arrays, False


#: the subpackages of this package whose code computes results (the report, the studies, the
#: command line and this store present or schedule them)
_RESULT_PACKAGES = ("physics", "paths", "scenes")
_SOLVER_SOURCES = {"lattice": ("lattice/*.py", "lattice/plugin/*.cpp", "lattice/plugin/*.h"),
                   "fem": ("fem/*.py",)}
_SOLVER_LIBRARIES = {"lattice": ("lammps", "mpich", "mpi4py", "numpy", "scipy"),
                     "fem": ("scikit-fem", "numpy", "scipy", "meshio")}


def _version(dist):
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def code_text(source: str) -> str:
    """The parsed code of a Python source without its docstrings (module, class and function
    docstrings dropped; comments never reach the parser): what a run executes, not how it reads."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree, annotate_fields=False, include_attributes=False)


def _result_modules():
    """This package's modules that compute results: those of `_RESULT_PACKAGES`."""
    for package in _RESULT_PACKAGES:
        yield from glob.glob(os.path.join(_HERE, package, "**", "*.py"), recursive=True)


@functools.lru_cache(maxsize=None)
def code_version(solver) -> str:
    """Hash of the code a run of `solver` executes and the versions of its libraries."""
    root = REPOSITORY
    files = [f for pattern in _SOLVER_SOURCES[solver] for f in glob.glob(os.path.join(root, pattern))]
    files += list(_result_modules())
    digest = hashlib.sha256()
    for f in sorted(files):
        digest.update(os.path.relpath(f, root).encode() + b"\0")
        with open(f, "rb") as fh:
            data = fh.read()
        digest.update((code_text(data.decode()).encode() if f.endswith(".py") else data) + b"\0")
    digest.update(json.dumps({d: _version(d) for d in _SOLVER_LIBRARIES[solver]},
                             sort_keys=True).encode())
    return digest.hexdigest()[:16]


def code_versions() -> dict:
    """Every solver's code version (`code_version`), by solver."""
    return {solver: code_version(solver) for solver in _SOLVER_SOURCES}


def key_of(data) -> str:
    """The store's one key of JSON-ready ``data``: 20 hex digits of the sha256 of its JSON with
    sorted keys (equal data, equal key, whatever the order of its dicts)."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:20]


def may_checkpoint() -> bool:
    """Whether a run may save its paths to checkpoints: not one that writes artefacts (their
    files come from the solver: it runs whole), nor one on several MPI ranks (every rank would
    write the file)."""
    from lattice import mpi_world

    from fem_vs_lattice import artefacts

    return artefacts.folder() is None and mpi_world.size() == 1


def checkpoint_file(scene_name, solver, params) -> str | None:
    """The checkpoint file of the unfinished path of a run, keyed as its record (`run_key`), in
    :data:`CHECKPOINTS`: the same run started again resumes from it. None where the
    run may not checkpoint (`may_checkpoint`)."""
    if not may_checkpoint():
        return None
    return os.path.join(folder(CHECKPOINTS),
                        f"{scene_name}-{solver}-{run_key(scene_name, solver, params)}.checkpoint")


def run_key(scene_name, solver, params) -> str:
    return key_of({"scene": scene_name, "solver": solver, "params": params, "code": code_version(solver)})


def record_path(scene_name, solver, params, ranks=1) -> str:
    """The run record's file: keyed by the parameters, and by the MPI rank count where it is not
    one (a one-rank record is the one sweeps and reports share)."""
    keyed = params if ranks == 1 else {**params, "mpi_ranks": ranks}
    return os.path.join(root(), f"{scene_name}-{solver}-{run_key(scene_name, solver, keyed)}.json")


def is_current_record(record, scene_name, solver, params, ranks=1) -> bool:
    """Is ``record`` the run record of these parameters, made by the current code on ``ranks``
    MPI ranks (a record without a rank count was made on one)?"""
    return (record.get("scene") == scene_name and record.get("solver") == solver
            and record.get("params") == params and record.get("mpi_ranks", 1) == ranks
            and record.get("code_version") == code_version(solver) and "result" in record)
