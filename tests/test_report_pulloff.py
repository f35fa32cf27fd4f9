"""The report's readings of run records: wall times, the mesh check, the preload map, the graded lattice."""


def test_a_design_curve_points_wall_adds_the_runs_before_a_resume_and_not_cached_paths():
    from fem_vs_lattice.report.pulloff import _wall
    rec = {"wall_time_s": 100.0,
           "size": {"dofs": 10,
                    "wrinkled": {"path_from_cache": False, "wall_time_s": 95.0,
                                 "resumed": [{"phase": "approach", "depth": 1.0, "wall_time_s": 40.0},
                                             {"phase": "retraction", "depth": 2.0, "wall_time_s": 300.0}]},
                    "flat": {"path_from_cache": True, "wall_time_s": 50.0,
                             "resumed": [{"phase": "approach", "depth": 1.0, "wall_time_s": 7.0}]}}}
    # the last resume holds the path's whole time up to its checkpoint; a cached path costs nothing
    assert _wall(rec) == "400 (wrinkled resumed, 300 s before; flat cached)"
    rec["size"]["wrinkled"]["resumed"] = []
    assert _wall(rec) == "100 (flat cached)"


def test_the_mesh_check_takes_its_16_mesh_values_from_the_design_curve_point_of_the_same_strain_and_eps(monkeypatch):
    import fem_vs_lattice.report.pulloff as rp
    coarse = {"pull_off_force": 10.0, "flat_pull_off_force": 20.0, "normalized_pull_off": 0.5,
              "contact_jumps": 3, "wall_time_s": 50.0}
    mesh = {"what": "w", "command_32": "c", "rows": [{"strain": 0.1, "eps": 0.25, "cells_per_wavelength_32": coarse}]}
    monkeypatch.setattr(rp, "load_record", lambda name: mesh)

    def point(eps, force):
        return {"params": {"strain": 0.1, "eps": eps}, "code_version": "v", "wall_time_s": 7.0, "size": {},
                "result": {"pull_off_force": force, "flat_pull_off_force": 20.0, "normalized_pull_off": force / 20.0,
                           "force_jumps": [{"detached": 1.0, "attached": None}]}}
    sweeps = {"pulloff-eps-sweep-fem": ("eps", "", (), {"points": [point(0.1, 9.0), point(0.25, 11.0)]})}
    text = rp._mesh_check(sweeps)
    assert "| 0.1 | 0.25 | 11.0000 (+10.0%) | 20.0000 (+0.0%) | 0.5500 (+10.0%) | 3 / 1 | 50 / 7 |" in text
    assert "10.00%" in text and "`v`" in text


def test_the_preload_map_boundary_is_where_the_normalized_pull_off_crosses_one_linear_in_the_preload():
    from fem_vs_lattice.report.preload_map import boundary_text, crossings
    # weakened at 0 and 10, enhanced at 30: crosses 1 at 10 + (1 - 0.8) * 20 / (1.2 - 0.8) = 20
    levels = [(0.0, 0.6), (10.0, 0.8), (30.0, 1.2)]
    assert crossings(levels) == [(20.0, "enhanced")]
    assert boundary_text(levels) == "enhanced above a preload of 20.0"
    # enhanced, then weakened deeper: the turn is told with its side
    assert crossings([(5.0, 1.5), (15.0, 0.5)]) == [(10.0, "weakened")]
    assert boundary_text([(2.0, 0.5), (60.0, 0.9)]) == "weakened at every preload (2.0 to 60.0)"


def test_each_solver_s_turn_to_enhanced_is_bracketed_and_the_two_turns_are_bounded_apart():
    from fem_vs_lattice.report.pulloff import _enhancement_onset, enhancement_turns, turns_apart

    def at(**n):
        return {solver: {"normalized_pull_off": v} for solver, v in n.items()}
    by_travel = {7.5: at(fem=0.63, lattice=0.64), 7.75: at(fem=0.63), 8.0: at(fem=1.69, lattice=0.64),
                 8.125: at(lattice=1.67), 9.0: at(fem=1.69, lattice=1.67)}
    turns = enhancement_turns(by_travel)
    assert turns == {"fem": (7.75, 8.0), "lattice": (8.0, 8.125)}
    # the FEM turns in (7.75, 8], the lattice in (8, 8.125]: anywhere from 0 to 0.375 apart
    assert turns_apart(turns["fem"], turns["lattice"]) == (0.0, 0.375)
    assert turns_apart((1.0, 2.0), (3.0, 3.5)) == (1.0, 2.5) == turns_apart((3.0, 3.5), (1.0, 2.0))
    text = _enhancement_onset(by_travel)
    assert "between 0 and 0.375 apart in travel" in text and "at most 1.6%" in text
    assert enhancement_turns({7.5: at(fem=0.6), 9.0: at(fem=0.7)}) == {}


def test_a_preload_study_reads_sweeps_and_cross_check_records_and_leaves_out_points_without_a_protocol(monkeypatch):
    import fem_vs_lattice.report.pulloff as rp

    def point(travel, normalized, protocol=True):
        result = {"normalized_pull_off": normalized}
        if protocol:
            result["protocol"] = {"deepest_below_crest": travel - 6.0, "largest_compressive_force": -0.1,
                                  "largest_contact_half_width": 3.0}
        return {"params": {"max_depth": travel}, "overrides": {"max_depth": str(travel)}, "result": result}
    files = {"cc": {"lattice": point(6.2, 0.58), "fem": point(6.2, 0.58, protocol=False)},
             "sweep": {"solver": "fem", "points": [point(8.0, 0.61), {"overrides": {"max_depth": "10"},
                                                                       "error": "PathFailed: no equilibrium"}]}}
    monkeypatch.setattr(rp, "load_record", files.get)
    runs, failures = rp._preload_runs(("cc", "sweep", "missing"))
    assert {s: [r["params"]["max_depth"] for r in recs] for s, recs in runs.items()} == {"lattice": [6.2], "fem": [8.0]}
    assert failures == ["fem at travel 10: PathFailed: no equilibrium"]


def test_the_preload_map_takes_each_point_once_and_reads_the_preload_off_the_wrinkled_path(monkeypatch):
    import fem_vs_lattice.report.preload_map as pm
    from fem_vs_lattice.scenes.registry import get_scene
    params = get_scene("pulloff").resolve("fem", {"strain": "0.05", "max_depth": "9"})

    def rec(forces, normalized):
        phases = ["approach"] * (len(forces) - 1) + ["retraction"]
        return {"params": dict(params), "wall_time_s": 1.0,
                "result": {"curve": {"force": forces, "phase": phases}, "normalized_pull_off": normalized,
                           "max_contacts": 2,
                           "pull_off_force": normalized, "flat_pull_off_force": 1.0}}
    files = {"a": {"points": [rec([0.0, -3.0, 12.5, 4.0, -20.0], 0.9),
                              {"overrides": {"strain": "0.05", "max_depth": "6.5"}, "error": "stopped"}]},
             "b": {"points": [rec([0.0, -1.0, 50.0, 1.0], 1.3), rec([0.0, -2.0, -4.5, -9.0], 0.7)]}}
    files["b"]["points"][1]["params"]["max_depth"] = 6.5
    monkeypatch.setattr(pm, "load_record", files.get)
    points, failures = pm.map_points(("a", "b"))
    # the travel-9 point of "b" repeats the one of "a"; the preload is the force at the deepest
    # point (the last of the approach), tensile on the shallow path; the failure at travel 6.5
    # is mended by "b"
    assert [(p, n) for p, n, _, _ in points[(0.1, 0.05)]] == [(-4.5, 0.7), (4.0, 0.9)]
    assert failures == []


def test_the_graded_page_reads_the_graded_jkr_against_the_uniform_lattice(monkeypatch):
    import fem_vs_lattice.report.graded as rg
    data = {"command": "c", "jkr": {"params": {"R": 90.0, "L": 200, "H": 100, "eps": 0.5},
                                    "uniform": {"source": "u.json", "atoms": 100, "wall_time_s": 9.0,
                                                "pull_off_force": 20.0, "pull_off_depth": 1.0},
                                    "graded": {"fine_rows": 20, "coarsest_spacing": 8, "atoms": 50, "wall_time_s": 3.0,
                                               "pull_off_force": 20.1, "pull_off_depth": 1.01, "failure": None},
                                    "relative_error": 0.005}}
    monkeypatch.setattr(rg, "load_record", lambda name: data if name == rg.DATA else None)
    text = rg.section(False, None)
    assert "| graded | 20.1000 | 1.010 |" in text
    assert "outside the target (+0.500%, target 0.3%)" in text


def test_the_graded_page_grades_the_larger_jkr_block_on_force_and_contact_half_width(monkeypatch):
    import fem_vs_lattice.report.graded as rg

    def record(spacing, pull_off, half_width):
        depth = [0.0, 1.0, 2.0, 1.0, 0.0]
        curve = {"depth": depth, "force": [0.0, -5.0, 10.0, -pull_off, -1.0],
                 "contact_radius": [0.0, 10.0, 20.0, half_width, 0.0],
                 "phase": ["approach"] * 3 + ["retraction"] * 2}
        return {"params": {"coarsest_spacing": spacing, "fine_rows": 20, "L": 400, "H": 200, "R": 200.0,
                           "eps": 0.5, "G": 2.0},
                "result": {"pull_off_force": pull_off, "pull_off_depth": 1.0, "pull_off_contact_radius": half_width,
                           "curve": curve},
                "size": {"atoms": 1000 // spacing, "force_evaluations": 10, "factorizations": 5}, "wall_time_s": 1.0}
    records = dict(zip(rg.JKR_PAIR, (record(1, 30.0, 20.0), record(8, 30.06, 21.5))))
    monkeypatch.setattr(rg, "load_record", records.get)
    text = rg._jkr_pair()
    assert "graded against uniform: within the target (+0.200%, target 0.3%)" in text
    assert "+1.50 spacings, outside the target of 1" in text
    records[rg.JKR_PAIR[1]] = None
    assert rg._jkr_pair() == ""


def test_the_graded_page_compares_each_deep_pull_off_with_the_uniform_lattice_at_its_own_step(monkeypatch):
    import fem_vs_lattice.report.graded as rg

    def record(spacing, min_step, pull_off, flat):
        size = {"wrinkled": {"force_evaluations": 10}, "flat": {"force_evaluations": 5}, "atoms": 100 // spacing}
        return {"params": {"coarsest_spacing": spacing, "fine_rows": 20, "min_step": min_step, "L": 84, "H": 100,
                           "h": 2, "R": 30.0, "eps": 0.5, "strain": 0.08, "max_depth": 4.5},
                "result": {"pull_off_force": pull_off, "flat_pull_off_force": flat,
                           "normalized_pull_off": pull_off / flat, "flat": {"pull_off_depth": 1.8}},
                "size": size, "wall_time_s": 1.0}
    records = {"pulloff-lattice-deep-uniform": record(1, 0.01, 10.0, 20.0),
               "pulloff-lattice-deep-graded": record(4, 0.01, 10.02, 20.0),
               "pulloff-lattice-deep-uniform-step0.002": record(1, 0.002, 11.0, 20.0),
               "pulloff-lattice-deep-graded-step0.002": record(4, 0.002, 10.945, 20.0)}
    monkeypatch.setattr(rg, "load_record", records.get)
    text = rg._deep_pulloff()
    assert "| +0.200% | +0.000% | +0.200% |" in text       # against the uniform at 0.01, not at 0.002
    assert "worst case: outside the target (-0.500%, target 0.3%)" in text


def test_the_pull_off_cell_onset_study_keeps_each_band_and_resumes_at_the_one_it_was_on(monkeypatch, tmp_path):
    import json

    import pytest

    import fem_vs_lattice.report.graded as rg
    import fem_vs_lattice.studies.benchmarks.graded as bg
    from fem_vs_lattice.provenance import Provenance

    out = tmp_path / "graded-lattice.json"
    computed = []

    class Stopped(Exception):
        pass

    def fake_case(grading, bilayer, length, height):
        computed.append(grading.fine_rows)
        if grading.fine_rows == 40:
            raise Stopped                      # the session stops during the deepest band
        return {"atoms": 1000 * grading.fine_rows, "critical_strain": 0.0237 + 1e-6 * grading.fine_rows,
                "n_waves": 24, "wall_time_s": 1.0, "fine_rows": grading.fine_rows,
                "transition_rows": 4, "coarsest_spacing": 16}
    monkeypatch.setattr(bg, "OUT", out)
    monkeypatch.setattr(bg, "onset_case", fake_case)
    with pytest.raises(Stopped):
        bg.onset_pulloff({"command": "c"}, Provenance("c"))
    cell = json.loads(out.read_text())["onset_pulloff"]
    assert [c["fine_rows"] for c in cell["graded"]] == [10, 20] and cell["complete"] is False
    assert cell["graded"][0]["change_from_finest"] == pytest.approx(-1e-5 / 0.02372)
    monkeypatch.setattr(rg, "load_record", lambda name: json.loads(out.read_text()) if name == rg.DATA else None)
    text = rg.section(False, None)
    assert "the deepest here has 20 fine rows" in text
    assert "25.12 waves in 2032" in text and "critical mode has 24 (wavelength 84.67)" in text
    # the next run takes the finished bands from the record and computes the deepest one only
    computed.clear()

    def deepest_case(grading, bilayer, length, height):
        computed.append(grading.fine_rows)
        return {"atoms": 40000, "critical_strain": 0.02374, "n_waves": 24, "wall_time_s": 1.0,
                "fine_rows": grading.fine_rows, "transition_rows": 4, "coarsest_spacing": 16}
    monkeypatch.setattr(bg, "onset_case", deepest_case)
    bg.onset_pulloff(json.loads(out.read_text()), Provenance("c"))
    cell = json.loads(out.read_text())["onset_pulloff"]
    assert computed == [40] and cell["complete"] is True
    assert [c["fine_rows"] for c in cell["graded"]] == [10, 20, 40]


def test_the_graded_page_shows_the_paper_cell_pull_off_with_the_wave_count_and_step_of_each_run(monkeypatch):
    import numpy as np

    import fem_vs_lattice.report.graded as rg

    def record(solver, waves, normalized, strain=0.1, eps=0.1, L=2032, flat=20.0):
        period = L * (1.0 - strain)
        x = np.linspace(0.0, period, 4 * max(waves, 1) * 8, endpoint=False)
        surface = {"x": list(x), "y": list(np.cos(2 * np.pi * waves * x / period))}
        size = {"wrinkled": {"n_waves": waves}, "dofs": 27854} if solver == "fem" else {"atoms": 57785}
        # contact jumps (a wrinkle came or went) and one that is not (a site of the contact edge)
        jumps = [{"phase": "retraction", "depth": 3.0 - k, "n_contacts_before": waves - k,
                  "n_contacts_after": waves - k - 1, "detached": 0, "attached": None} for k in range(waves)]
        jumps += [{"phase": "retraction", "depth": 0.5, "detached": None, "attached": None}]
        return {"solver": solver, "size": size, "wall_time_s": 600.0,
                "params": {"eps": eps, "strain": strain, "R": 2000.0, "min_step": 0.1, "h": 4, "L": L, "H": 1000,
                           "max_depth": 12.0, "protocol": "default"},
                "result": {"pull_off_force": flat * normalized, "flat_pull_off_force": flat,
                           "normalized_pull_off": normalized, "force_jumps": jumps, "start_surface": surface}}
    records = {"pulloff-fem-paper-L2032": record("fem", 25, 0.5275),
               "pulloff-fem-paper-L2032-24waves": record("fem", 24, 0.5237),
               "pulloff-eps-sweep-fem": {"points": [record("fem", 25, 0.7574, eps=0.25, L=2022, flat=40.0)]}}
    monkeypatch.setattr(rg, "load_record", records.get)
    text = rg._paper_cell_pulloff(24, 25)
    assert "(R = 2000)" in text and "wave count (25) and the lattice's (24)" in text
    assert ("| `pulloff-fem-paper-L2032` | fem | 0.1 | 0.1 | 25 | 27,854 unknowns | 0.02 | 10.5500 | 20.0000 | 0.5275 "
            "| 25 | 600 |") in text
    assert "| `pulloff-fem-paper-L2032-24waves` | fem | 0.1 | 0.1 | 24 |" in text and "lattice" not in text.split("\n\n")[1]
    assert "The lattice against the FEM" not in text
    records["pulloff-lattice-paper-L2032"] = record("lattice", 24, 0.4606)
    records["pulloff-lattice-paper-L2032-strain0"] = record("lattice", 0, 1.0, strain=0.0, flat=21.0)
    records["pulloff-lattice-paper-L2032-eps0.25"] = record("lattice", 24, 0.8, eps=0.25)
    records["pulloff-lattice-paper-L2032-eps1.0-strain0"] = record("lattice", 0, 1.0, strain=0.0, eps=1.0, flat=99.0)
    text = rg._paper_cell_pulloff(24, 25)
    assert "| `pulloff-lattice-paper-L2032` | lattice | 0.1 | 0.1 | 24 | 57,785 atoms | 0.1 |" in text
    assert "| `pulloff-lattice-paper-L2032-strain0` | lattice | 0.1 | 0 | - | 57,785 atoms | 0.1 |" in text
    # a flat run against the flat path of a FEM record of its eps, of any strain, on the nearest
    # cell; the eps 1.0 flat run has none
    flats = [line for line in text.split("flat path of the same eps")[1].split("The lattice against")[0].splitlines()
             if line.startswith("| `")]
    assert flats == ["| `pulloff-lattice-paper-L2032-strain0` | 0.1 | 21.000 | 20.000 | 2032 x 1000 | +5.0% |"]
    against = [line for line in text.split("The lattice against the FEM")[1].splitlines() if line.startswith("| `")]
    # strain 0.1 against the FEM on its own cell with its 24 waves, not Eq. 3's 25; eps 0.25 against
    # the FEM's sweep on the paper's 2022 cell; the flat run has no wrinkled counterpart
    assert len(against) == 2
    assert against[0].startswith("| `pulloff-lattice-paper-L2032` | 0.1 | 0.1 | 24 | 2032 x 1000, 24 waves | 9.212 | 10.474 |")
    assert "outside the target (-12.049%, target 10.0%) | < 1 (weakened): agrees (0.461) |" in against[0]
    assert "| 0.25 | 0.1 | 24 | 2022 x 1000, 25 waves |" in against[1] and "within the target (+5.625%" in against[1]
    assert "lattice retraction: 24->23 at 3.000," in text and "FEM retraction: 24->23 at 3.000," in text
    monkeypatch.setattr(rg, "load_record", lambda name: None)
    assert rg._paper_cell_pulloff(24, 25) == ""


def test_the_min_step_study_compares_each_step_with_the_finest(monkeypatch):
    import fem_vs_lattice.report.graded as rg

    def record(min_step, pull_off, pulloff_step=None):
        params = {"min_step": min_step, **({"pulloff_step": pulloff_step} if pulloff_step else {})}
        path = {"force_evaluations": 100, "factorizations": 10, "wall_time_s": 5.0}
        return {"params": params, "size": {"atoms": 1811, "wrinkled": path, "flat": path},
                "result": {"pull_off_force": pull_off, "flat_pull_off_force": 20.0,
                           "normalized_pull_off": pull_off / 20.0, "force_jumps": []}}
    small = rg.MIN_STEP_STUDY["small cross-check"]
    records = {small[0]: record(0.01, 12.0), small[3]: record(0.1, 11.88), small[5]: record(0.1, 12.0, 0.01)}
    monkeypatch.setattr(rg, "load_record", records.get)
    rows = [line for line in rg._min_step_study().splitlines() if line.startswith("| small")]
    assert len(rows) == 3
    assert "| 0.1 | 0.1 | 1,811 | 11.8800 | 20.0000 | 0.5940 | -1.00% | +0.00% | -1.00% | 0 | 200 | 20 | 10 |" in rows[1]
    assert "| 0.1 | 0.01 |" in rows[2] and "| -0.00% |" not in rows[2] and "+0.00%" in rows[2]
    monkeypatch.setattr(rg, "load_record", lambda name: None)
    assert rg._min_step_study() == ""


def test_the_preload_map_refuses_a_committed_point_whose_retraction_ended_attached(monkeypatch):
    import fem_vs_lattice.report.preload_map as pm
    from fem_vs_lattice.scenes.registry import get_scene

    def point(strain, n_last):
        params = get_scene("pulloff").resolve("fem", {"strain": str(strain), "protocol": "published"})
        curve = {"depth": [1.0, -8.23], "force": [-59.4, -21.9], "n_contacts": [2, n_last]}
        flat = {"curve": {"depth": [1.0, -8.23], "force": [-61.5, 0.0], "n_contacts": [1, 0]}}
        return {"params": params, "overrides": {"strain": str(strain), "protocol": "published"},
                "result": {"curve": curve, "flat": flat, "normalized_pull_off": 0.97,
                           "protocol": {"largest_compressive_force": 40.0}}}
    monkeypatch.setattr(pm, "load_record", lambda name: {"points": [point(0.025, 1), point(0.05, 0)]})
    monkeypatch.setattr(pm, "preload", lambda r: 40.0)
    points, failures = pm.map_points(files=("f",))
    assert [k for k in points] == [(0.1, 0.05)]
    (name, overrides, error), = failures
    assert overrides["strain"] == "0.025" and error == (
        "NoResult: the wrinkled path's retraction ended at depth -8.23 with the indenter still attached "
        "(1 contact segments, force -21.9): no pull-off (read off the record)")
