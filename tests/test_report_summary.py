"""The agreement summary reads every committed record kind and compares like with like."""
import json
import math

import numpy as np

from fem_vs_lattice.physics.references import jkr_force, jkr_pull_off_force
from fem_vs_lattice.report.summary import _jkr_rows, committed_records


def _jkr(solver, R, L, H, force):
    a = np.linspace(2.0, 12.0, 6)  # contact points on Eq. 4 with gamma 1.7, unevenly spaced in depth
    curve = {"depth": list(np.sqrt(a)), "contact_radius": list(a), "force": list(jkr_force(a, 2.0, R, 1.7)),
             "phase": ["approach"] * len(a)}
    return {"scene": "jkr", "solver": solver,
            "params": {"G": 2.0, "lam": 40.0, "eps": 0.5, "sigma": 1.5, "rc": 6.0, "R": R, "L": L, "H": H},
            "result": {"pull_off_force": force, "pull_off_contact_radius": 10.0, "gamma_fit": 1.7,
                       "gamma_predicted": 1.68, "curve": curve}}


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
    gamma = rows["JKR R = 200, 200 x 100: gamma from the Eq. 4 fit (depth-weighted)"]
    assert gamma[1:3] == ("1.7", "1.7")  # the fit of the records' curves


def test_a_domain_with_a_uniform_and_a_graded_lattice_run_shows_the_uniform_one():
    graded = _jkr("lattice", 200.0, 400, 200, 30.3)
    graded["params"]["coarsest_spacing"] = 8
    records = [("g", graded), ("u", _jkr("lattice", 200.0, 400, 200, 30.2))]
    row = {r[0]: r for r in _jkr_rows(records)}["JKR R = 200, 400 x 200: pull-off force"]
    assert row[1] == "30.2" and row[-1] == "u"


def test_the_papers_design_curve_readings_are_checked_against_the_number():
    from fem_vs_lattice.report.summary import paper_pulloff_reading

    assert paper_pulloff_reading("strain", 0.05, 1.12) == "> 1 (enhanced): agrees (1.120)"
    assert paper_pulloff_reading("strain", 0.1, 1.05) == "< 1 (weakened): DISAGREES (1.050)"
    assert paper_pulloff_reading("eps", 0.5, 0.93).endswith("agrees (0.930)")
    assert paper_pulloff_reading("eps", 0.5, 0.85).startswith("about 1 (crossover): DISAGREES")
    assert paper_pulloff_reading("eps", 0.75, 0.9) is None      # the paper reads nothing there
    assert paper_pulloff_reading("strain", 0.2) == "< 1 (plateau)"


def test_the_eps_crossover_is_interpolated_and_read_against_the_papers_critical_eps():
    from fem_vs_lattice.report.summary import crossover, paper_crossover_reading

    assert crossover([0.1, 0.25, 0.5], [0.5, 0.75, 1.25]) == 0.375
    assert abs(crossover([0.1, 0.5], [1.2, 0.8]) - 0.3) < 1e-12   # from above, too
    assert crossover([0.1, 0.5, 1.0], [0.5, 1.0, 1.4]) == 0.5     # a point on the level
    assert crossover([0.1, 0.5], [0.5, 0.9]) is None
    shown, holds = paper_crossover_reading([0.1, 0.25, 0.5], [0.529, 0.757, 1.116])
    assert holds and "eps = 0.419" in shown
    assert paper_crossover_reading([0.1, 0.25], [0.9, 1.1])[1] is False     # crosses at 0.175
    assert paper_crossover_reading([0.1, 0.25], [0.5, 0.6])[1] is None


def _jump(phase, before, after, size):
    return {"phase": phase, "n_contacts_before": before, "n_contacts_after": after, "size": size,
            "detached": 0 if after < before else None, "attached": 0 if after > before else None}


def test_the_papers_section_5_1_statements_are_read_off_a_result():
    from fem_vs_lattice.report.pulloff import sec51_reading

    wrinkled = [_jump("approach", 0, 1, -2.0), _jump("approach", 1, 3, -3.0),
                _jump("retraction", 3, 2, 5.0), _jump("retraction", 2, 1, 6.0), _jump("retraction", 1, 0, 7.0)]
    flat = [_jump("approach", 0, 1, -40.0), _jump("retraction", 1, 0, 30.0)]
    r = {"force_jumps": wrinkled, "flat": {"force_jumps": flat},
         "curve": {"depth": [0.0, 10.0, 3.0], "contacts": [[], [(-390.0, 410.0)], [(-100.0, 90.0)]]}}
    one_by_one, pull_in, smooth, radius = sec51_reading(r)
    assert one_by_one[2] and "3 detachment jumps" in one_by_one[1] and "3 of them" in one_by_one[1]
    assert pull_in[2] and "3, flat bilayer's 40" in pull_in[1]
    assert smooth[2] and radius[2] and "400" in radius[1]
    # a flat curve with a jump between its first contact and its pull-off is not smooth; a
    # contact 150 wide is not the paper's 400; a pull-in as large as the flat one is not suppressed
    flat.insert(1, _jump("retraction", 1, 1, 4.0))
    r["curve"]["contacts"][1] = [(-150.0, 150.0)]
    wrinkled[1]["size"] = -40.0
    _, pull_in, smooth, radius = sec51_reading(r)
    assert not smooth[2] and not radius[2] and not pull_in[2]


def test_the_travel_study_is_read_per_strain_at_its_deepest_travel():
    from fem_vs_lattice.report import pulloff as report_pulloff

    def case(strain, travel, normalized, flat):
        return {"strain": strain, "travel": travel, "pull_off_force": normalized * flat,
                "flat_pull_off_force": flat, "normalized_pull_off": normalized, "max_contacts": 3,
                "max_contact_half_width": 10 * travel, "flat_max_contact_half_width": 9 * travel,
                "max_compressive_force": travel, "contact_jumps": 2,
                "newton_iterations": {"wrinkled": 1, "flat": 1}, "wall_time_s": 1.0}
    data = {"command": "c", "depth_steps": {}, "travels": [case(0.05, 12, 0.7, 20.0), case(0.05, 26, 1.5, 20.0),
                                                          case(0.1, 26, 0.8, 20.01)]}
    status = report_pulloff._travel_status(data)
    assert "at travel 26" in status and "strain 0.05: > 1 (enhanced): agrees (1.500)" in status
    assert "strain 0.1: < 1 (weakened): agrees (0.800)" in status and "0.700" not in status
    text = report_pulloff._travel(data, {})
    assert "within 0.1 %" in text and "strain 0.05: 0.700 at travel 12, 1.500 at travel 26" in text
    data["travels"][2]["flat_pull_off_force"] = 21.0      # a flat pull-off that moved with the travel
    assert "a spread of 4.8% with the travel" in report_pulloff._travel(data, {})


def test_first_page_gives_each_scene_its_verdicts_and_the_paper_s_claims():
    from fem_vs_lattice.report.first_page import TARGETS, _verdict, claims, page

    assert _verdict(0.059, TARGETS["pull-off force"]) == "agrees (+5.9%, target 8%)"
    assert _verdict(-0.081, 0.08) == "DIFFERS (-8.1%, target 8%)"
    text = page(False, [("jkr.md", "JKR")])
    assert len(text.splitlines()) < 250
    # the JKR rows: lattice against the FEM on the same 200 x 100 domain, for R = 90, 200, 400
    jkr = [line for line in text.splitlines() if line.startswith("| ") and "| 200 x 100 |" in line]
    assert [line.split(" | ")[0] for line in jkr] == ["| 90", "| 200", "| 400"]
    rows = claims()
    verdicts = {(claim, source.rpartition("`")[0].rpartition("`")[2]): verdict for claim, _, verdict, source in rows}
    five = "Sec. 5: normalized pull-off > 1 (enhanced) at strain 0.05 (eps 0.1)"
    # the paper's Sec. 5.2 reading at 5 % strain is not borne out at the scene's default travel,
    # and the row says what the published protocol gives; under that protocol it is
    assert verdicts[(five, "pulloff-strain-sweep-fem")].startswith("DISAGREES")
    assert "under the published protocol it agrees" in verdicts[(five, "pulloff-strain-sweep-fem")]
    assert verdicts[(five, "pulloff-strain-sweep-fem-published")] == "agrees"
    assert verdicts[("Sec. 5: normalized pull-off < 1 (weakened) at strain 0.1 (eps 0.1)", "pulloff-strain-sweep-fem")] == "agrees"
    # each reading of a design curve once per protocol, side by side
    claims_in_order = [claim for claim, *_ in rows]
    assert claims_in_order.index(five) + 1 == len(claims_in_order) - claims_in_order[::-1].index(five) - 1
    assert sum(v.startswith(("agrees", "DISAGREES")) for v in verdicts.values()) == len(verdicts)


def test_a_pull_off_point_between_the_two_solvers_turns_is_told_with_both_turns(monkeypatch):
    import fem_vs_lattice.report.first_page as fp

    def rec(solver, travel, force):
        return {"params": {"h": 2, "R": 30.0, "Gf": 200.0, "Gs": 2.0, "L": 84, "H": 20, "strain": 0.08,
                           "eps": 0.5, "max_depth": travel},
                "result": {"pull_off_force": force, "normalized_pull_off": force / 20.0}, "solver": solver}
    pairs = [(rec("lattice", 7.0, 12.7), rec("fem", 7.0, 12.6)), (rec("lattice", 8.0, 12.7), rec("fem", 8.0, 33.8)),
             (rec("lattice", 9.0, 33.5), rec("fem", 9.0, 33.8))]
    monkeypatch.setattr(fp, "preload_turns", lambda params: {"fem": (7.875, 7.9375), "lattice": (8.0625, 8.09375)})
    row = fp.pulloff_table({"84 x 20": pairs}).splitlines()[-1]
    assert "DIFFERS (-62.4%, target 10%) at travel 8 (strain 0.08, eps 0.5)" in row
    assert ("the FEM's turns between travel 7.875 and 7.9375, the lattice's between 8.0625 and 8.09375, "
            "at most 0.21875 apart; the other 2 points within 0.9%") in row


def test_the_summary_pairs_a_lattice_pull_off_with_the_fem_run_of_its_wave_count():
    import fem_vs_lattice.report.first_page as fp

    def rec(solver, waves, normalized):
        size = {"wrinkled": {"n_waves": waves}} if solver == "fem" else {}
        period = 2032 * 0.9
        x = [period * k / 400 for k in range(400)]
        surface = {"x": x, "y": [math.cos(2 * math.pi * waves * v / period) for v in x]}
        return {"scene": "pulloff", "solver": solver, "size": size,
                "params": {"h": 4, "R": 2000.0, "Gf": 200.0, "Gs": 2.0, "L": 2032, "H": 1000, "strain": 0.1,
                           "eps": 0.1, "max_depth": 12.0, "protocol": "default"},
                "result": {"pull_off_force": 20.0 * normalized, "normalized_pull_off": normalized,
                           "start_surface": surface}}
    # Eq. 3's 25 waves, then the lattice's 24 (sorted by file name), then the lattice
    records = [("pulloff-fem-paper-L2032", rec("fem", 25, 0.5275)),
               ("pulloff-fem-paper-L2032-24waves", rec("fem", 24, 0.5237)),
               ("pulloff-lattice-paper-L2032", rec("lattice", 24, 0.4606))]
    [(lat, fem)] = fp._pulloff_groups(records)["2032 x 1000, h 4, R 2000"]
    assert fem["result"]["normalized_pull_off"] == 0.5237
    records[1] = ("pulloff-fem-paper-L2032-23waves", rec("fem", 23, 0.5111))
    [(lat, fem)] = fp._pulloff_groups(records)["2032 x 1000, h 4, R 2000"]
    assert fem["result"]["normalized_pull_off"] == 0.5111      # none matches: the last, as before


def test_pull_off_rows_keep_each_protocol_and_travel_apart():
    """One case (bilayer, strain, eps, domain) indented three ways gives three pairs of rows, each
    labelled by how it was indented, lattice and FEM paired only within one way."""
    from fem_vs_lattice.report.summary import _pulloff_rows

    def rec(solver, normalized, **indentation):
        params = {"h": 4, "R": 2000.0, "Gf": 200.0, "Gs": 2.0, "L": 2032, "H": 1000, "strain": 0.1,
                  "eps": 0.5, "initial_gap": 6.0, "max_depth": 12.0, "protocol": "default", **indentation}
        return {"scene": "pulloff", "solver": solver, "params": params,
                "result": {"pull_off_force": 60.0 * normalized, "normalized_pull_off": normalized}}
    records = [("a", rec("fem", 1.116)), ("b", rec("fem", 1.077, protocol="published")),
               ("c", rec("lattice", 1.10, protocol="published")), ("d", rec("fem", 0.9, max_depth=9.0))]
    rows = {r[0]: r for r in _pulloff_rows(records)}
    head = "pull-off: strain 0.1, eps 0.5, h 4, Gf/Gs 100, R 2000, 2032 x 1000"
    assert rows[f"{head}: normalized pull-off"][1:3] == ("-", "1.116")
    published = rows[f"{head}, published protocol: normalized pull-off"]
    assert published[1:3] == ("1.1", "1.077") and published[-1] == "c, b"
    assert rows[f"{head}, travel 9 from 6 above the crest: normalized pull-off"][1:3] == ("-", "0.9")
    assert len(rows) == 6
