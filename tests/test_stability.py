"""Stability matrix cases that are cheap enough for the default run: the documented refusal of an
inverted element by both solvers, finite pull-off under violent adhesion, and the rule that a
non-finite result is never reported as converged."""
import math

import numpy as np
import pytest

from fem.newton import SolverFailed
from fem_vs_lattice.studies.stability import _invert_fem, _invert_lattice, run_case
from fem_vs_lattice.paths.indentation import lattice_indentation


def test_lattice_refuses_an_inverted_element_with_its_atoms():
    cell = run_case(_invert_lattice)
    assert cell["outcome"] == "stopped" and cell["error"] == "LatticeError"
    assert "non-positive area" in cell["message"] and "(inverted)" in cell["message"]


def test_fem_refuses_steps_that_invert_an_element():
    """Confined compression to -1 of the height: the area between the held lines is zero at
    t = 0.5, so no equilibrium exists beyond; the solver must stop there with an accepted state
    that is still uninverted."""
    with pytest.raises(SolverFailed) as info:
        _invert_fem()
    exc = info.value
    assert 0.4 < exc.t_reached <= 0.5 and exc.last_state.t == exc.t_reached
    accepted = [r for r in exc.history if r.accepted]
    assert accepted and all(r.t1 <= 0.5 for r in accepted)
    assert all(r.min_J > 0 for r in accepted if not math.isnan(r.min_J))


def test_violent_adhesion_gives_a_finite_larger_pull_off():
    """Lattice, R = 10 on a 34 x 14 block: eps = 2 (gamma about 4x that of eps = 0.5) pulls off
    at a finite force more than twice that of eps = 0.5 (Eq. 5: x gamma^(2/3), about 2.5)."""
    forces = {}
    for eps in (0.5, 2.0):
        out = lattice_indentation(2.0, 40.0, 10.0, eps, 1.5, 6.0, 34, 14, max_depth=5.0, force_tolerance=1e-5,
                                  keep_surfaces=False)
        assert out["complete"] and np.all(np.isfinite(out["curve"]["force"]))
        # pulled off: a jump on retraction, the path ending with (almost) no force
        assert any(j["phase"] == "retraction" for j in out["jumps"])
        assert abs(out["curve"]["force"][-1]) < 0.05 * out["pull_off_force"]
        forces[eps] = out["pull_off_force"]
    assert math.isfinite(forces[2.0]) and forces[2.0] > 2.0 * forces[0.5] > 0


def test_a_non_finite_result_is_never_converged():
    cell = run_case(lambda: ({"pull_off_force": float("nan")}, {}, ""))
    assert cell["outcome"] == "failed" and "non-finite" in cell["message"]


def test_an_undocumented_exception_is_a_failure_not_a_stop():
    def broken():
        raise KeyError("x")
    assert run_case(broken)["outcome"] == "failed"


def test_committed_matrix_is_finite_and_violent_adhesion_pulls_off_harder():
    """reports/data/stability.json (if committed): no converged cell without a finite key result,
    every cell a known outcome, and eps = 2 pulls off harder than eps = 0.5 in both solvers."""
    import os

    from fem_vs_lattice.report.tools import REPORTS
    from fem_vs_lattice.results import read_json

    path = os.path.join(REPORTS, "data", "stability.json")
    if not os.path.exists(path):
        pytest.skip("no committed stability matrix")
    rows = {r["case"]: r for r in read_json(path)["rows"]}
    for row in rows.values():
        for solver in ("fem", "lattice"):
            cell = row[solver]
            assert cell["outcome"] in ("converged", "stopped", "failed", "timed out", "not run")
            if cell["outcome"] == "converged":
                assert all(v is None or math.isfinite(v) for v in cell["key"].values())
            else:
                assert cell["message"]
    if "jkr eps=2" in rows and "jkr R=20" in rows:
        for solver in ("fem", "lattice"):
            strong, base = rows["jkr eps=2"][solver], rows["jkr R=20"][solver]
            if strong["outcome"] == base["outcome"] == "converged":
                assert strong["key"]["pull_off_force"] > base["key"]["pull_off_force"] > 0


def test_rerunning_one_solver_keeps_the_other_solvers_committed_cell(tmp_path, monkeypatch):
    from fem_vs_lattice.studies import stability
    from fem_vs_lattice.results import read_json, write_json

    (tmp_path / "data").mkdir()
    kept = {"outcome": "converged", "key": {"x": 1.0}, "counts": {}, "note": "", "wall_time_s": 1.0}
    write_json(tmp_path / "data" / "stability.json",
               {"rows": [{"case": "a", "description": "old", "fem": kept, "lattice": kept}]})
    monkeypatch.setattr(stability, "REPORTS", str(tmp_path))
    monkeypatch.setattr(stability, "CASES", (("a", "new", {"fem": lambda: 1 / 0,
                                                           "lattice": lambda: ({"x": 2.0}, {}, "")}),))
    stability.main(["--solver", "lattice", "a"])
    row = read_json(tmp_path / "data" / "stability.json")["rows"][0]
    assert row["fem"] == kept and row["description"] == "new"
    assert row["lattice"]["outcome"] == "converged" and row["lattice"]["key"] == {"x": 2.0}


def test_committed_r4000_row_pulls_off_near_eq5_after_the_contact_outgrew_eq6():
    """The R = 4000 FEM cell (paper domain, travel 4): the contact grew past Eq. 6's pull-off
    half-width on approach, so the most tensile force on retraction is the JKR pull-off. Measured
    (fem_vs_lattice.studies.stability --solver fem "jkr R=4000"): 79.82 against Eq. 5's 78.22 (+2.0 %),
    at a half-width 139.7 against Eq. 6's 128.8 (+8.4 %), largest contact 225.4."""
    import os

    from fem_vs_lattice.report.tools import REPORTS
    from fem_vs_lattice.results import read_json

    path = os.path.join(REPORTS, "data", "stability.json")
    if not os.path.exists(path):
        pytest.skip("no committed stability matrix")
    cell = {r["case"]: r for r in read_json(path)["rows"]}["jkr R=4000"]["fem"]
    assert cell["outcome"] == "converged"
    k = cell["key"]
    assert k["max_contact_radius"] > 1.5 * k["eq6_pull_off_contact_radius"]
    assert k["pull_off_force"] == pytest.approx(k["eq5_pull_off_force"], rel=0.03)
    assert k["pull_off_contact_radius"] == pytest.approx(k["eq6_pull_off_contact_radius"], rel=0.10)
