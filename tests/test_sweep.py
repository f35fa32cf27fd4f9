"""Sweeps: points run through the cache, in parallel processes or on any concurrent.futures
executor (a local Dask cluster here); failures are recorded; an interrupted sweep resumes."""
import os

import pytest

from fem_vs_lattice import store
from fem_vs_lattice.studies import runs as run_cache, sweep
from fem_vs_lattice.physics.references import uniaxial_plane_strain
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.results import read_json, write_json
from fem_vs_lattice.scenes.base import SceneError

G, LAM = 2.0, 40.0


@pytest.fixture
def runs(tmp_path, monkeypatch):
    """An empty run cache of this test's own (workers inherit it through the environment)."""
    folder = tmp_path / "runs"
    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(folder))
    return folder


@pytest.fixture
def counted(monkeypatch):
    """The uniaxial FEM runner, counting its calls (in this process: jobs=1)."""
    calls = []
    original = get_scene("uniaxial").runners["fem"]

    def runner(p):
        calls.append(p["stretch"])
        return original(p)

    monkeypatch.setitem(get_scene("uniaxial").runners, "fem", runner)
    return calls


def _assert_patch_test(entry, stretch):
    exact = uniaxial_plane_strain(G, LAM, stretch)
    assert entry["params"]["stretch"] == stretch
    assert entry["result"]["nominal_stress"] == pytest.approx(exact["nominal_stress"], rel=1e-8)


def test_grid_is_every_combination_first_name_slowest():
    points = sweep.grid({"L": "4"}, {"stretch": ["1.1", "1.2"], "lam": ["40", "400"]})
    assert points == [{"L": "4", "stretch": "1.1", "lam": "40"}, {"L": "4", "stretch": "1.1", "lam": "400"},
                      {"L": "4", "stretch": "1.2", "lam": "40"}, {"L": "4", "stretch": "1.2", "lam": "400"}]


def test_parallel_sweep_with_a_failing_point(runs):
    # lattice uniaxial at stretch 0.05 inverts an element: LAMMPS stops with an error
    points = [{"stretch": 1.2, "L": 6, "H": 6}, {"stretch": 0.05}, {"stretch": 0.9, "L": 6, "H": 6}]
    out = sweep.run_sweep("uniaxial", "lattice", points, jobs=2, progress=None)
    assert out["failed"] == 1
    first, bad, last = out["points"]
    _assert_patch_test(first, 1.2)
    _assert_patch_test(last, 0.9)
    assert "inverted" in bad["error"] and bad["overrides"] == {"stretch": 0.05}
    # the two good points are cached, the failure is not
    assert len(list(runs.glob("uniaxial-lattice-*.json"))) == 2


def test_interrupted_sweep_resumes_from_the_cache(runs, counted, monkeypatch):
    points = [{"stretch": s} for s in (1.1, 1.2, 1.3)]
    original = get_scene("uniaxial").runners["fem"]

    def interrupted(p):
        if p["stretch"] == 1.2:
            raise KeyboardInterrupt  # Ctrl-C in the middle of the second point
        return original(p)

    monkeypatch.setitem(get_scene("uniaxial").runners, "fem", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep("uniaxial", "fem", points, progress=None)
    assert len(list(runs.iterdir())) == 1  # the first point's record, nothing half-written
    monkeypatch.setitem(get_scene("uniaxial").runners, "fem", original)
    calls = []
    monkeypatch.setitem(get_scene("uniaxial").runners, "fem",
                        lambda p: calls.append(p["stretch"]) or original(p))
    out = sweep.run_sweep("uniaxial", "fem", points, progress=None)
    assert calls == [1.2, 1.3] and sweep.points_from_cache(out["points"]) == [0]
    for entry, p in zip(out["points"], points):
        _assert_patch_test(entry, p["stretch"])


def _without_provenance(record):
    return {k: v for k, v in record.items() if k != "provenance"}


def test_cached_record_is_reused_and_a_broken_one_recomputed(runs, counted):
    first = run_cache.cached_run("uniaxial", "fem", {"stretch": "1.1"})
    again = run_cache.cached_run("uniaxial", "fem", {"stretch": 1.1})
    assert counted == [1.1] and _without_provenance(again) == _without_provenance(first)
    # the reused record says so, and keeps the provenance of the run that made it
    assert not first["provenance"]["from_cache"] and again["provenance"]["from_cache"]
    assert again["provenance"]["computed"] == first["provenance"]
    (path,) = runs.iterdir()
    path.write_text(path.read_text()[:50])  # a record cut short (not by our atomic writer)
    run_cache.cached_run("uniaxial", "fem", {"stretch": 1.1})
    assert counted == [1.1, 1.1] and read_json(path)["result"] == first["result"]


def test_the_key_holds_the_code_version(monkeypatch):
    params = get_scene("uniaxial").resolve("fem", {})
    before = store.record_path("uniaxial", "fem", params)
    assert store.code_version("fem") != store.code_version("lattice")
    monkeypatch.setattr(store, "code_version", lambda solver: "other code")
    assert store.record_path("uniaxial", "fem", params) != before


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "record.json"
    write_json(path, {"a": 1.0})

    def cut(fd):        # interrupted after the new text was written, before it is on disk
        raise KeyboardInterrupt

    monkeypatch.setattr("fem.files.os.fsync", cut)
    with pytest.raises(KeyboardInterrupt):
        write_json(path, {"a": 2.0})
    assert read_json(path) == {"a": 1.0}
    assert os.listdir(tmp_path) == ["record.json"]


def test_bad_points_and_job_counts_are_refused_before_running(runs, counted):
    with pytest.raises(SceneError, match=r"sweep point 1 .*stretch must be > 0"):
        sweep.run_sweep("uniaxial", "fem", [{"stretch": 1.1}, {"stretch": -1}])
    with pytest.raises(SceneError, match="--jobs must be a whole number from 1 to"):
        sweep.run_sweep("uniaxial", "fem", [{"stretch": 1.1}], jobs=0)
    with pytest.raises(SceneError, match="at least one point"):
        sweep.run_sweep("uniaxial", "fem", [])
    assert counted == []


def test_sweep_on_a_local_dask_cluster(runs):
    distributed = pytest.importorskip(
        "distributed", reason="dask[distributed] not installed (pip install -e '.[dask]')")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        points = [{"stretch": 1.15}, {"stretch": 0.85}]
        out = sweep.run_sweep("uniaxial", "fem", points, executor=client.get_executor(),
                              progress=None)
    assert out["failed"] == 0
    for entry, p in zip(out["points"], points):
        _assert_patch_test(entry, p["stretch"])
    assert len(list(runs.glob("uniaxial-fem-*.json"))) == 2
