"""Run records cached by what decides them, so reports and sweeps reuse finished runs and an
interrupted sweep resumes where it stopped.

Key: sha256 of (scene, solver, every resolved parameter, the solver's code version). The code
version (`code_version`) hashes the code a run of that solver executes (its package, the LAMMPS
plugin, the scene, path and comparison modules) and the versions of the numerical libraries, so
a record made by other code is never taken for a current one; the report, benchmark and
command-line modules are left out (they do not change results). Python files are hashed as
parsed code without their docstrings (`code_text`; comments never reach the parser), so an edit
of the documentation keeps the cache. Folder: the cache root of `store`
(`$FEM_VS_LATTICE_RUNS`, else `cache/runs` at the repository root), the records directly in it.

Records are written atomically (`store.cached`): a run interrupted at any point leaves either no
record or a whole one. A record that cannot be read, or that is not the one its name says, is
named on stderr, recomputed and replaced.
"""
from __future__ import annotations

import ast
import functools
import glob
import hashlib
import json
import os
from importlib import metadata

from . import store
from .registry import get_scene

_HERE = os.path.dirname(os.path.abspath(__file__))
_ROOT = os.path.normpath(os.path.join(_HERE, ".."))

#: modules of this package that present or schedule results but do not compute them
_NOT_RESULT_CODE = ("__init__.py", "__main__.py", "artefacts.py", "cache.py", "cli.py",
                    "ladder.py", "memory.py", "mpi_launch.py", "results.py", "stability.py",
                    "store.py", "sweep.py")
_SOLVER_SOURCES = {"lattice": ("lattice/*.py", "lattice/plugin/*.cpp", "lattice/plugin/*.h"),
                   "fem": ("fem/*.py",)}
_SOLVER_LIBRARIES = {"lattice": ("lammps", "mpich", "numpy", "scipy"),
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
    """This package's modules that compute results: every one but the report, the benchmarks
    and `_NOT_RESULT_CODE`."""
    for f in glob.glob(os.path.join(_HERE, "**", "*.py"), recursive=True):
        rel = os.path.relpath(f, _HERE)
        if (os.path.basename(f) not in _NOT_RESULT_CODE and not rel.startswith("report")
                and not rel.startswith("benchmarks")):
            yield f


@functools.lru_cache(maxsize=None)
def code_version(solver) -> str:
    """Hash of the code a run of `solver` executes and the versions of its libraries."""
    root = os.path.normpath(_ROOT)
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


def run_key(scene_name, solver, params) -> str:
    text = json.dumps({"scene": scene_name, "solver": solver, "params": params,
                       "code": code_version(solver)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def record_path(scene_name, solver, params) -> str:
    return os.path.join(store.root(), f"{scene_name}-{solver}-{run_key(scene_name, solver, params)}.json")


def cached_run(scene_name, solver, overrides=None, refresh=False) -> dict:
    """The run record for these parameters: from the cache if present, else run and store."""
    scene = get_scene(scene_name)
    params = scene.resolve(solver, overrides)

    def is_current(record):
        return (record.get("scene") == scene_name and record.get("solver") == solver
                and record.get("params") == params and record.get("code_version") == code_version(solver)
                and "result" in record)

    def run():
        return {**scene.run(solver, params), "code_version": code_version(solver)}
    return store.cached(record_path(scene_name, solver, params), is_current, run, reuse=not refresh)[0]
