"""Scene runs through the run cache, so reports and sweeps reuse finished runs and an
interrupted sweep resumes where it stopped (`store` keys, writes and reads the records)."""
from __future__ import annotations

from fem_vs_lattice import store
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.scenes.registry import get_scene


def cached_run(scene_name, solver, overrides=None, refresh=False) -> dict:
    """The run record for these parameters: from the cache if present, else run and store. Its
    provenance block says which (`Provenance.stamp`): the stored record keeps the block it was
    made with, the returned one says whether it came from the cache."""
    scene = get_scene(scene_name)
    params = scene.resolve(solver, overrides)
    provenance = Provenance()

    def run():
        return provenance.stamp({**scene.run(solver, params),
                                 "code_version": store.code_version(solver)}, from_cache=False)
    record, hit = store.cached(store.record_path(scene_name, solver, params),
                               lambda r: store.is_current_record(r, scene_name, solver, params),
                               run, reuse=not refresh)
    return provenance.stamp(record, from_cache=True) if hit else record
