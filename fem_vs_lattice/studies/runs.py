"""Scene runs through the run cache, so reports and sweeps reuse finished runs and an
interrupted sweep resumes where it stopped (`store` keys, writes and reads the records)."""
from __future__ import annotations

from fem_vs_lattice import store
from fem_vs_lattice.scenes.registry import get_scene


def cached_run(scene_name, solver, overrides=None, refresh=False) -> dict:
    """The run record for these parameters: from the cache if present, else run and store."""
    scene = get_scene(scene_name)
    params = scene.resolve(solver, overrides)

    def run():
        return {**scene.run(solver, params), "code_version": store.code_version(solver)}
    return store.cached(store.record_path(scene_name, solver, params),
                        lambda record: store.is_current_record(record, scene_name, solver, params),
                        run, reuse=not refresh)[0]
