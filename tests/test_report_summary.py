"""The agreement summary reads every committed record kind and compares like with like."""
import json

from fem_vs_lattice.references import jkr_pull_off_force
from fem_vs_lattice.report_summary import _jkr_rows, committed_records


def _jkr(solver, R, L, H, force):
    return {"scene": "jkr", "solver": solver,
            "params": {"G": 2.0, "lam": 40.0, "eps": 0.5, "sigma": 1.5, "rc": 6.0, "R": R, "L": L, "H": H},
            "result": {"pull_off_force": force, "pull_off_contact_radius": 10.0, "gamma_fit": 1.7,
                       "gamma_predicted": 1.68}}


def test_records_of_every_file_kind_are_found(tmp_path):
    (tmp_path / "one.json").write_text(json.dumps(_jkr("fem", 90.0, 200, 100, 20.0)))
    (tmp_path / "pair.json").write_text(json.dumps({"fem": _jkr("fem", 50.0, 100, 50, 1.0),
                                                    "lattice": _jkr("lattice", 50.0, 100, 50, 1.1)}))
    (tmp_path / "sweep.json").write_text(json.dumps({"points": [_jkr("fem", 400.0, 200, 100, 3.0)]}))
    (tmp_path / "other.json").write_text(json.dumps({"rows": [1, 2], "case": {"scene": "jkr"}}))
    (tmp_path / "per_solver.json").write_text(json.dumps({"fem": {"points": [_jkr("fem", 30.0, 84, 20, 2.0)],
                                                                  "failures": []}}))
    stems = [s for s, _ in committed_records(tmp_path)]
    assert stems == ["one", "pair:fem", "pair:lattice", "per_solver:fem[0]", "sweep[0]"]


def test_lattice_and_fem_are_paired_only_on_the_same_domain():
    records = [("a", _jkr("fem", 200.0, 1000, 800, 28.5)), ("b", _jkr("fem", 200.0, 200, 100, 29.0)),
               ("c", _jkr("lattice", 200.0, 200, 100, 31.9))]
    rows = {r[0]: r for r in _jkr_rows(records)}
    same = rows["JKR R = 200, 200 x 100: pull-off force"]
    assert same[1:3] == ("31.9", "29")
    assert same[5] == "+10.0%"  # lattice vs FEM on the same domain
    paper_domain = rows["JKR R = 200, 1000 x 800: pull-off force"]
    assert paper_domain[1] == "-" and paper_domain[5] == "-"
    assert float(paper_domain[3]) == float(f"{jkr_pull_off_force(2.0, 200.0, 1.68):.4g}")


def test_the_papers_design_curve_readings_are_checked_against_the_number():
    from fem_vs_lattice.report_summary import paper_pulloff_reading

    assert paper_pulloff_reading("strain", 0.05, 1.12) == "> 1 (enhanced): agrees (1.120)"
    assert paper_pulloff_reading("strain", 0.1, 1.05) == "< 1 (weakened): DISAGREES (1.050)"
    assert paper_pulloff_reading("eps", 0.5, 0.93).endswith("agrees (0.930)")
    assert paper_pulloff_reading("eps", 0.5, 0.85).startswith("about 1 (crossover): DISAGREES")
    assert paper_pulloff_reading("eps", 0.75, 0.9) is None      # the paper reads nothing there
    assert paper_pulloff_reading("strain", 0.2) == "< 1 (plateau)"
