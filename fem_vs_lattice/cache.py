"""Run records cached by their scene's parameters, so reports and sweeps reuse finished runs and an
interrupted sweep resumes where it stopped.

Key: sha256 of (scene, solver, every resolved parameter). Folder: `$FEM_VS_LATTICE_RUNS`, else
`cache/runs` at the repository root (ignored by git). Records are written atomically.
"""
from __future__ import annotations

import hashlib
import json
import os

from .registry import get_scene
from .results import read_json, write_json

_ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def runs_folder() -> str:
    return os.environ.get("FEM_VS_LATTICE_RUNS", os.path.join(_ROOT, "cache", "runs"))


def run_key(scene_name, solver, params) -> str:
    text = json.dumps({"scene": scene_name, "solver": solver, "params": params}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def cached_run(scene_name, solver, overrides=None, refresh=False) -> dict:
    """The run record for these parameters: from the cache if present, else run and store."""
    scene = get_scene(scene_name)
    params = scene.resolve(solver, overrides)
    path = os.path.join(runs_folder(), f"{scene_name}-{solver}-{run_key(scene_name, solver, params)}.json")
    if not refresh and os.path.exists(path):
        return read_json(path)
    record = scene.run(solver, params)
    write_json(path, record)
    return record
