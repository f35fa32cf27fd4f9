"""The pull-off report's readings of run records: wall times, the mesh check."""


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
