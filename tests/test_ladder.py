"""The error-against-run-time ladder: errors and 'cheapest run' bookkeeping, and two cheap rungs
whose numbers are known (FEM and lattice wrinkle onsets against Eq. 3)."""
import os

import pytest

from fem_vs_lattice.studies import ladder
from fem_vs_lattice.physics.references import wrinkle_onset_strain
from fem_vs_lattice.report.tools import REPORTS
from fem_vs_lattice.results import read_json

EQ3 = wrinkle_onset_strain(2.0, 200.0)


def _point(solver, err, wall, reference=False):
    return {"solver": solver, "label": f"{solver} {err} {wall}", "error_closed_form": err,
            "error_fem": err, "wall_time_s": wall, "reference": reference}


def test_cheapest_is_the_fastest_run_under_each_threshold():
    pts = [_point("fem", 0.2, 1.0), _point("fem", 0.04, 5.0), _point("fem", 0.008, 3.0),
           _point("fem", 0.0, 0.5, reference=True), _point("lattice", 0.07, 2.0)]
    c = ladder.cheapest(pts, "error_fem")
    assert c["fem"]["1%"]["wall_time_s"] == 3.0      # the reference itself does not count
    assert c["fem"]["5%"]["wall_time_s"] == 3.0      # cheaper than the 4 % run
    assert c["lattice"]["5%"] is None and c["lattice"]["10%"]["error"] == 0.07
    c = ladder.cheapest(pts, "error_closed_form")
    assert c["fem"]["1%"]["wall_time_s"] == 0.5


def test_a_scene_rung_whose_paths_came_from_the_path_cache_costs_its_paths_own_times():
    """The run of a rung whose path another run had computed took next to no time: its cost is
    the sum of its paths' own times (the rung that showed 0.0 s and was picked as cheapest)."""
    fresh = {"wall_time_s": 16.0, "size": {"dofs": 10, "wrinkled": {"wall_time_s": 8.3, "path_from_cache": False},
                                           "flat": {"wall_time_s": 7.3, "path_from_cache": False}}}
    assert ladder._scene_rung_time(fresh) == 16.0
    cached = {"wall_time_s": 0.04, "size": {"dofs": 10, "wrinkled": {"wall_time_s": 8.3, "path_from_cache": True},
                                            "flat": {"wall_time_s": 7.3, "path_from_cache": False}}}
    assert ladder._scene_rung_time(cached) == pytest.approx(15.6)
    assert ladder._scene_rung_time({"wall_time_s": 3.0, "size": {"atoms": 5}}) == 3.0


@pytest.fixture()
def runs(tmp_path, monkeypatch):
    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(tmp_path))
    return tmp_path


def test_fem_onset_rung_is_within_one_percent_of_eq3_and_cached(runs):
    """16 intervals per wavelength, 2 film layers, H = 300: measured 0.2 % below Eq. 3."""
    knobs = dict(cells_per_wavelength=16, film_layers=2, growth=1.25, bulk_size=40.0)
    result, size, _, reused = ladder.run_rung("wrinkle", "fem", "library", knobs)
    assert result["critical_strain"] == pytest.approx(EQ3, rel=0.01)
    assert size["dofs"] > 0 and len(os.listdir(runs)) == 1 and not reused
    again, _, _, reused = ladder.run_rung("wrinkle", "fem", "library", knobs)     # from the cache
    assert again == result and reused


def test_lattice_onset_rung_sits_a_few_percent_below_eq3():
    """Lattice cell 42 x 20, two film rows: measured 2.1 % below Eq. 3 (4.4 % at H = 60, where the
    depth no longer matters: the lattice's two-row film; the shallow cell is stiffer)."""
    result, _ = ladder._wrinkle_lattice(dict(L=42, H=20, xtol=1e-4))
    assert result["n_waves"] == 1
    assert 0.01 < 1 - result["critical_strain"] / EQ3 < 0.06


def test_committed_ladders_are_consistent():
    for scene in ladder.RUNGS:
        path = os.path.join(REPORTS, "data", f"ladder-{scene}.json")
        if not os.path.exists(path):
            continue
        data = read_json(path)
        pts = [p for p in data["points"] if "value" in p]
        for p in pts:
            if data["closed_form"] is None:            # pull-off: the converged FEM only
                assert p["error_closed_form"] is None
            else:
                assert p["error_closed_form"] == pytest.approx(abs(p["value"] / data["closed_form"]["value"] - 1))
        for key in ("cheapest_closed_form", "cheapest_fem"):
            for solver, by_t in data[key].items():
                for t, best in by_t.items():
                    if best is not None:
                        assert best["error"] <= float(t.rstrip("%")) / 100


def test_fem_rungs_name_their_element():
    assert ladder.label("fem", "library", {}) == "fem P2 mixed, default"
    assert (ladder.label("fem", "library", dict(contact_size=0.5, formulation="displacement", degree=1))
            == "fem P1 displacement, contact_size=0.5")
    assert ladder.label("lattice", "scene", dict(ftol=1e-5, min_style="cg")) == "lattice scene ftol=1e-05, min_style=cg"


def test_p1_onset_rung_is_far_too_stiff_on_the_default_mesh(runs):
    """Element order at fixed mesh (32 intervals per wavelength, 2 through the film): P2 elements
    bend the two-row film within 0.6 % of Eq. 3, linear ones lock in bending and more than double
    the onset strain (measured 0.05129 against 0.02400)."""
    p2, s2, _, _ = ladder.run_rung("wrinkle", "fem", "library", dict(formulation="displacement", degree=2))
    p1, s1, _, _ = ladder.run_rung("wrinkle", "fem", "library", dict(formulation="displacement", degree=1))
    assert p2["critical_strain"] == pytest.approx(EQ3, rel=0.01)
    assert 2.0 < p1["critical_strain"] / p2["critical_strain"] < 2.3
    assert s1["dofs"] < s2["dofs"] / 3


def test_a_jkr_record_from_before_min_style_is_the_cg_run():
    made = {"R": 50.0, "ftol": 1e-5}
    record = {"params": made, "result": {}}
    assert ladder._same_scene_params(record, {**made, "min_style": "cg"})
    assert not ladder._same_scene_params(record, {**made, "min_style": "newton"})
    assert not ladder._same_scene_params({"params": made}, {**made, "min_style": "cg"})  # unfinished


def test_every_scene_rung_names_only_parameters_its_scene_and_solver_read():
    from fem_vs_lattice.scenes.registry import get_scene

    for scene, rungs in ladder.RUNGS.items():
        for solver, route, knobs in rungs:
            if route == "scene":    # a wrong name would stop the ladder at this rung
                knobs = {k: v for k, v in knobs.items() if k != "reference"}
                params = get_scene(scene).resolve(solver, ladder._scene_overrides(scene, knobs))
                assert all(params[k] == v for k, v in knobs.items())
