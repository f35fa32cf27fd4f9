"""Stability matrix (issue #7 item 2): stiff and extreme cases, each run once per solver, with
its outcome recorded exactly.

Outcome of a run:
  * ``converged``: the solver returned; ``key`` is its headline number (finite, checked);
  * ``stopped``: the solver refused or stopped with one of its documented errors (``message`` is
    the exception's text, exactly as raised);
  * ``failed``: anything else (an undocumented exception, a non-finite number);
  * ``timed out``: still running after ``TIME_LIMIT`` (the run is abandoned);
  * ``not run``: too expensive for this machine (``message`` says why).
Every case is small (reduced domains, named in its description) so the whole matrix takes
minutes. Scene runs go through `studies.runs.cached_run`; cases needing a knob a scene does not expose
call the solver libraries. `python -m fem_vs_lattice.studies.stability` writes reports/data/stability.json
after every case (finished scene runs come from the cache); `... stability CASE ...` reruns the
named cases only, `... stability --solver lattice CASE ...` one solver's cells of them (the other
solver's committed cells are kept). Wall times are measured on a 2-core
machine shared with other jobs.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time

import numpy as np

from fem_vs_lattice.studies.runs import cached_run
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.paths.measures import pull_off_index
from fem_vs_lattice.physics.references import jkr_pull_off_force, wrinkle_onset_strain, wrinkle_wavelength
from fem_vs_lattice.results import REPORTS
from fem_vs_lattice.scenes import cases
from fem_vs_lattice.scenes.cases import CROSSCHECK_FEM, JKR_QUICK, PAPER_BILAYER
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import read_json, write_json

COMMAND = "python -m fem_vs_lattice.studies.stability"

#: the small JKR scene of the matrix (the quick report's)
JKR_SMALL = JKR_QUICK
#: the small pull-off cross-check scene with the FEM's cross-check mesh; the pull-off rows change
#: one parameter each
PULLOFF_SMALL = {**cases.PULLOFF_SMALL, **CROSSCHECK_FEM}


def _documented_errors():
    """Exception types the solvers document as a refusal or a stop (anything else is 'failed')."""
    from fem_vs_lattice.paths import PathFailed
    from fem_vs_lattice.paths.indentation import IndentationFailed
    from fem_vs_lattice.scenes.base import NoResult, SceneError, solver_failures
    return (*solver_failures(), IndentationFailed, PathFailed, SceneError, NoResult, ValueError)


# ---------------------------------------------------------------------------------- runners
# Each returns (key: dict of finite numbers, counts: dict, note: str) or raises.

def _wrinkle_onset_fem(Gs, lam_s, Gf, lam_f, h, H):
    from fem.wrinkle import neutral_stability_curve

    out = neutral_stability_curve(Gs, lam_s, Gf, lam_f, h, H,
                                  np.linspace(0.6, 1.6, 9) * wrinkle_wavelength(h, Gs, Gf))
    key = {"critical_strain": out["critical_strain"], "wavelength": out["wavelength"],
           "eq3_critical_strain": wrinkle_onset_strain(Gs, Gf)}
    return key, {"tangent_assemblies": out["evaluations"], "dofs": out["dofs"]}, ""


def _wrinkle_onset_lattice(Gs, lam_s, Gf, lam_f, h, L, H):
    from lattice.wrinkle import BilayerCompression

    with BilayerCompression(Gs, lam_s, Gf, lam_f, h, L, H) as cell:
        e_c, _ = cell.critical_strain(xtol=1e-6)
        key = {"critical_strain": e_c, "eq3_critical_strain": wrinkle_onset_strain(Gs, Gf)}
        return key, {"newton_iterations_flat_column": cell.onset_force_evaluations,
                     "atoms": cell.atoms}, ""


def _scene_jkr(solver, overrides):
    rec = cached_run("jkr", solver, {**JKR_SMALL, **overrides})
    r, s = rec["result"], rec["size"]
    # the depth of the most tensile state: negative when the surface follows the indenter above
    # its start (a neck), as the lattice does at eps = 2
    i = pull_off_index(r["curve"]["force"], r["curve"]["phase"])
    key = {"pull_off_force": r["pull_off_force"], "pull_off_contact_radius": r["pull_off_contact_radius"],
           "pull_off_depth": r["curve"]["depth"][i], "eq5_pull_off_force": r["eq5_pull_off_force"]}
    counts = {k: s[k] for k in ("force_evaluations", "newton_iterations", "accepted_steps", "atoms", "dofs")
              if k in s}
    return key, {**counts, "wall_time_s": rec["wall_time_s"]}, ""


#: the R = 4000 row: the jkr scene on its own (the paper's) domain with a travel of 4 instead of
#: 9. The pull-off (the most tensile state on retraction, near Eq. 6's half-width) needs only a
#: contact that has grown past that half-width on approach; travel 4 takes it to about 1.75 x
#: Eq. 6's half-width (the row's max_contact_radius says by how much), at a fraction of the
#: depth steps of travel 9
JKR_R4000 = {"R": 4000.0, "max_depth": 4.0}


def _scene_jkr_full_domain_fem(overrides):
    rec = cached_run("jkr", "fem", overrides)
    r, s = rec["result"], rec["size"]
    key = {"pull_off_force": r["pull_off_force"], "pull_off_contact_radius": r["pull_off_contact_radius"],
           "eq5_pull_off_force": r["eq5_pull_off_force"],
           "eq6_pull_off_contact_radius": r["eq6_pull_off_contact_radius"],
           "max_contact_radius": max(r["curve"]["contact_radius"])}
    return key, {"newton_iterations": s["newton_iterations"], "dofs": s["dofs"],
                 "wall_time_s": rec["wall_time_s"]}, ""


def _jkr_big_step(solver, step, max_depth=5.5):
    """Fixed depth steps of `step` (10x the solvers' default first step of 0.25) on JKR_SMALL,
    travelling to `max_depth` (the steps 0, 2.5, 5 reach contact; the baseline's 3 would not):
    the path's smallest, first and largest step all `step`, so no end of a branch is located
    closer than that and the jumps are taken by descents."""
    from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
    from fem_vs_lattice.paths.indentation import depth_controls, fem_indentation, lattice_indentation

    law = lattice_adhesion_law(0.5, 1.5, 6.0)
    p = JKR_SMALL
    controls = depth_controls(solver, 2.0, law.gamma, p["R"], initial=step, tolerance=step, max=step)
    if solver == "fem":
        out = fem_indentation(2.0, 40.0, p["R"], law, p["L"], p["H"], max_depth=max_depth, controls=controls,
                              keep_surfaces=False)
        counts = {"newton_iterations": int(sum(out["curve"]["iterations"]))}
    else:
        out = lattice_indentation(2.0, 40.0, p["R"], 0.5, 1.5, 6.0, p["L"], p["H"], max_depth=max_depth,
                                  controls=controls, force_tolerance=1e-5, keep_surfaces=False)
        counts = {"force_evaluations": out["solver_counts"]["evaluations"]}
    counts["accepted_steps"] = out["accepted_steps"]
    key = {"pull_off_force": out["pull_off_force"],
           "eq5_pull_off_force": float(jkr_pull_off_force(2.0, p["R"], law.gamma))}
    return key, counts, f"{len(out['jumps'])} jumps marked"


#: the cell of the 30 % row: four wrinkles of the paper's bilayer, 84 deep (the period-doubled
#: wave's length, so that the bottom does not hold the doubling back); with four waves a doubled
#: valley folds until the surface touches itself, which is what the row tests
COMPRESS_30 = {"L": 168, "H": 84, "lattice_H": 84, "strain_max": 0.30, "strain_step": 0.01}


def _compress_30(solver):
    """The wrinkle scene's path to 30 % on the COMPRESS_30 cell, through the cache. Both solvers
    stop with SurfaceSelfContact where the top surface crosses itself (no self-contact model)."""
    rec = cached_run("wrinkle", solver, get_scene("wrinkle").overrides_for(solver, COMPRESS_30))
    r = rec["result"]
    c = r["amplitude_curve"]
    key = {"critical_strain": r["critical_strain"], "final_strain": c["strain"][-1],
           "final_amplitude": c["amplitude"][-1], "period_doubling_strain": r["period_doubling_strain"]}
    counts = {k: rec["size"][k] for k in ("newton_iterations", "force_evaluations_path", "atoms", "dofs")
              if k in rec["size"]}
    note = f"{r['wave_count_at_end']} waves at the last strain (seeded {r['n_waves']})"
    return key, {**counts, "wall_time_s": rec["wall_time_s"]}, note


def _scene_pulloff(solver, overrides):
    rec = cached_run("pulloff", solver, get_scene("pulloff").overrides_for(solver, {**PULLOFF_SMALL, **overrides}))
    r, s = rec["result"], rec["size"]
    key = {"pull_off_force": r["pull_off_force"], "flat_pull_off_force": r["flat_pull_off_force"],
           "normalized_pull_off": r["normalized_pull_off"], "max_contacts": r["max_contacts"]}
    runs = [s[name] for name in ("wrinkled", "flat") if name in s]
    # the lattice counts its force evaluations per stage (compression, approach, retraction)
    total = lambda v: sum(v.values()) if isinstance(v, dict) else v
    counts = {k: sum(total(run[k]) for run in runs) for k in ("force_evaluations", "newton_iterations")
              if all(k in run for run in runs)}
    counts.update({k: s[k] for k in ("atoms", "dofs") if k in s})
    note = f"{len(r['force_jumps'])} force jumps"
    return key, {**counts, "wall_time_s": rec["wall_time_s"]}, note


def _scene_uniaxial(solver, stretch):
    rec = cached_run("uniaxial", solver, {"stretch": stretch})
    key = {k: rec["result"][k] for k in ("lateral_stretch", "nominal_stress")}
    return key, {"wall_time_s": rec["wall_time_s"]}, "; ".join(rec["checks"])


def _scene_wrinkle(solver, overrides):
    rec = cached_run("wrinkle", solver, get_scene("wrinkle").overrides_for(solver, overrides))
    r = rec["result"]
    return ({"critical_strain": r["critical_strain"], "final_amplitude": r["amplitude_curve"]["amplitude"][-1]},
            {"wall_time_s": rec["wall_time_s"]}, "")


def _invert_lattice():
    """A 4 x 4 block, the atom in the middle moved 3 spacings down, through its element."""
    from lattice.builders import Material, block
    from lattice.engine import LatticeSession

    lattice = block(4, 4, Material(2.0, 40.0))
    x = lattice.positions.copy()
    centre = int(np.argmin(np.hypot(x[:, 0] - 2.0, x[:, 1] - 2.0)))
    x[centre, 1] -= 3.0
    with LatticeSession(lattice) as s:
        s.hold("bottom", x=True, y=True)
        s.set_positions(x)
        stats = s.minimize()
        return {"max_force": stats.max_force}, {"force_evaluations": stats.force_evaluations}, ""


def _invert_fem():
    """Confined compression of a 10 x 10 block (4 x 4 P2/P1 cells): bottom fixed, sides and top
    held in x, top prescribed 20 down (2 H) in one step. The area between the held lines vanishes
    at half the step, so some J <= 0 is forced: the step must be refused (cut) until the solver
    stops; no inverted state may be accepted."""
    from fem.constraints import Constraints
    from fem.material import NeoHookean
    from fem.mesh import rectangle
    from fem.newton import NewtonSolver
    from fem.solid import Solid

    solid = Solid(rectangle(10.0, 10.0, 4, 4), NeoHookean(2.0, 40.0))
    c = Constraints(solid.n_u)
    bottom, top = solid.boundary_nodes("bottom"), solid.boundary_nodes("top")
    sides = np.setdiff1d(np.concatenate([solid.boundary_nodes("left"), solid.boundary_nodes("right"), top]),
                         bottom)
    c.fix(solid.node_dofs(bottom), 0.0)
    c.fix(solid.node_dofs(sides, 0), 0.0)
    c.fix(solid.node_dofs(top, 1), lambda t: -20.0 * t)
    sol = NewtonSolver(solid, c).solve(t_end=1.0, dt=1.0)
    return ({"min_J": min(s.min_J for s in sol.accepted_steps)},
            {"newton_iterations": int(np.sum(sol.newton_iterations))}, "")


WR = PAPER_BILAYER

#: (case id, description, {solver: callable})
CASES = (
    ("wrinkle lam/G=1e4", "wrinkle onset, lam = 1e4 G in both layers; FEM H=150, lattice cell 42 x 40",
     {"fem": lambda: _wrinkle_onset_fem(2.0, 2e4, 200.0, 2e6, 2, 150),
      "lattice": lambda: _wrinkle_onset_lattice(2.0, 2e4, 200.0, 2e6, 2, 42, 40)}),
    ("wrinkle lam/G=1e5", "wrinkle onset, lam = 1e5 G in both layers; FEM H=150, lattice cell 42 x 40",
     {"fem": lambda: _wrinkle_onset_fem(2.0, 2e5, 200.0, 2e7, 2, 150),
      "lattice": lambda: _wrinkle_onset_lattice(2.0, 2e5, 200.0, 2e7, 2, 42, 40)}),
    ("wrinkle Gf/Gs=1e3", "wrinkle onset, Gf = 2000 (lam = 20 G); FEM H=300, lattice cell 87 x 90",
     {"fem": lambda: _wrinkle_onset_fem(2.0, 40.0, 2000.0, 4e4, 2, 300),
      "lattice": lambda: _wrinkle_onset_lattice(2.0, 40.0, 2000.0, 4e4, 2, 87, 90)}),
    ("wrinkle Gf/Gs=1e4", "wrinkle onset, Gf = 20000 (lam = 20 G); FEM H=600, lattice cell 188 x 120",
     {"fem": lambda: _wrinkle_onset_fem(2.0, 40.0, 20000.0, 4e5, 2, 600),
      "lattice": lambda: _wrinkle_onset_lattice(2.0, 40.0, 20000.0, 4e5, 2, 188, 120)}),
    ("jkr eps=0.05", "jkr R=20 on 46 x 24, weak adhesion; travel 5.5 (with the baseline's 3 the "
                     "indenter never reaches contact)",
     {s: (lambda s=s: _scene_jkr(s, {"eps": 0.05, "max_depth": 5.5})) for s in ("fem", "lattice")}),
    ("jkr eps=2", "jkr R=20 on 46 x 24, violent jump to contact",
     {s: (lambda s=s: _scene_jkr(s, {"eps": 2.0})) for s in ("fem", "lattice")}),
    ("jkr lam/G=1e4", "jkr R=20 on 46 x 24, lam = 2e4; travel 5.5 (with the baseline's 3 the stiffer "
                      "block never reaches contact)",
     {s: (lambda s=s: _scene_jkr(s, {"lam": 2e4, "max_depth": 5.5})) for s in ("fem", "lattice")}),
    ("jkr R=20", "jkr R=20 (eps = 0.5) on 46 x 24, travel 3: the baseline of the JKR rows; "
                 "contact of a few lattice spacings",
     {s: (lambda s=s: _scene_jkr(s, {})) for s in ("fem", "lattice")}),
    ("jkr depth step 10x", "jkr R=20 on 46 x 24, travel 5.5, fixed depth steps of 2.5 (10x the "
                           "default first step)",
     {s: (lambda s=s: _jkr_big_step(s, 2.5)) for s in ("fem", "lattice")}),
    ("element inversion", "lattice: 4 x 4 block, one atom moved 3 down; FEM: 10 x 10 block, confined "
                          "(sides and top held in x), top prescribed 20 down in one step",
     {"fem": _invert_fem, "lattice": _invert_lattice}),
    ("wrinkle compression 30 %", "wrinkle scene's path to 30 % (steps of 0.01 past onset) on a "
                                 "168 x 84 cell (4 waves; the FEM folds into self-contact there, "
                                 "not on 84 x 84 or 84 x 30)",
     {s: (lambda s=s: _compress_30(s)) for s in ("fem", "lattice")}),
    ("pulloff strain 0.3", "pulloff cross-check scene (84 x 20, h = 2, R = 30, eps = 0.5, travel "
                           "4.5) compressed to 30 % instead of 8 %: past period doubling, folds may form",
     {s: (lambda s=s: _scene_pulloff(s, {"strain": 0.3})) for s in ("fem", "lattice")}),
    ("pulloff eps=2", "pulloff cross-check scene (84 x 20, h = 2, R = 30, strain 0.08, travel 4.5) "
                      "with eps = 2: violent jump to contact on the wrinkles",
     {s: (lambda s=s: _scene_pulloff(s, {"eps": 2.0})) for s in ("fem", "lattice")}),
    ("pulloff R=200", "pulloff cross-check scene with R = 200 on a wider cell L = 168 (4 wrinkles "
                      "of 42; the lattice's interacting arc, 119 wide, plus 2 rc must fit the "
                      "compressed period 154.6), H = 20, h = 2, eps = 0.5, strain 0.08, travel 4.5",
     {s: (lambda s=s: _scene_pulloff(s, {"R": 200.0, "L": 168})) for s in ("fem", "lattice")}),
    ("pulloff Gf/Gs=1e3", "pulloff cross-check scene with Gf = 2000, lam_f = 40000 on L = 87 "
                          "(one onset wavelength of Eq. 3, 87.1; on this 20-deep cell one wave is "
                          "also the FEM's lowest mode, 0.00757 against 0.00882 for two), H = 20, "
                          "h = 2, R = 30, eps = 0.5, strain 0.08, travel 4.5",
     {s: (lambda s=s: _scene_pulloff(s, {"Gf": 2000.0, "lam_f": 40000.0, "L": 87,
                                         "cells_per_wavelength": 64}))
      for s in ("fem", "lattice")}),
    ("uniaxial stretch 0.5", "uniaxial 10 x 10 block compressed to stretch 0.5, past the surface "
                             "(Biot) instability: a patch-test result only on the homogeneous branch",
     {s: (lambda s=s: _scene_uniaxial(s, 0.5)) for s in ("fem", "lattice")}),
    ("uniaxial stretch 0.2", "uniaxial 10 x 10 block compressed to stretch 0.2",
     {s: (lambda s=s: _scene_uniaxial(s, 0.2)) for s in ("fem", "lattice")}),
    ("jkr no contact", "jkr R=20 on 46 x 24, travel 1: the indenter, 6 above the surface at the "
                       "start, never touches it",
     {s: (lambda s=s: _scene_jkr(s, {"max_depth": 1.0})) for s in ("fem", "lattice")}),
    ("wrinkle strain_max below onset", "wrinkle scene to strain_max 0.02, between half Eq. 3's "
                                       "onset and the computed onsets; FEM H = 40, lattice 40 x 10",
     {"fem": lambda: _scene_wrinkle("fem", {"strain_max": 0.02, "H": 40}),
      "lattice": lambda: _scene_wrinkle("lattice", {"strain_max": 0.02, "L": 40, "lattice_H": 10})}),
    ("jkr R=4000", "jkr R=4000 on the paper's 1000 x 800 domain (FEM), travel 4 instead of the "
                   "scene's 9; lattice not run",
     {"fem": lambda: _scene_jkr_full_domain_fem(JKR_R4000),
      "lattice": "not run: a lattice block holding the R=4000 contact (L >= 550) has > 5e4 atoms, "
                 "beyond what the lattice's indentation path costs on this machine (paths benchmark)"}),
)


def _finite(d):
    return all(v is None or (isinstance(v, (int, float)) and math.isfinite(v)) for v in d.values())


class CaseTimeLimit(BaseException):
    """A case still running when its time limit expired. Not an Exception: the solvers'
    handlers (e.g. the LAMMPS session's, which wraps any Exception) must not catch it."""


def _expired(signum, frame):
    raise CaseTimeLimit


#: wall-time limit of one solver on one case (s): the matrix is a set of small cases, and a
#: solver still running after this long is recorded as such instead of holding up the rest
TIME_LIMIT = 480
#: cases that need longer: two paths (wrinkled and flat) of a pull-off, a compression path to
#: 30 %, and the R = 4000 indentation on the paper's domain (JKR_R4000: after the jump to contact
#: its depth steps are small, the contact edge moving fast with depth, each a solve on 13,885
#: unknowns)
CASE_TIME_LIMITS = {"wrinkle compression 30 %": 2400, "pulloff strain 0.3": 1500,
                    "pulloff eps=2": 1500, "pulloff R=200": 1500, "pulloff Gf/Gs=1e3": 1500,
                    "jkr R=4000": 3600}


def run_case(fn, time_limit=TIME_LIMIT):
    """One cell of the matrix: outcome, key result or message, counts, wall time. The limit is
    checked whenever control is back in Python (between LAMMPS commands, Newton iterations)."""
    if isinstance(fn, str):
        return {"outcome": "not run", "message": fn, "wall_time_s": None}
    tic = time.perf_counter()
    previous = signal.signal(signal.SIGALRM, _expired)
    signal.setitimer(signal.ITIMER_REAL, time_limit)
    try:
        key, counts, note = fn()
    except CaseTimeLimit:
        return {"outcome": "timed out", "message": f"still running after the matrix's limit of "
                f"{time_limit} s (wall time on the shared cores)", "wall_time_s": time.perf_counter() - tic}
    except _documented_errors() as exc:
        return {"outcome": "stopped", "error": type(exc).__name__, "message": str(exc),
                "wall_time_s": time.perf_counter() - tic}
    except Exception as exc:
        return {"outcome": "failed", "error": type(exc).__name__, "message": str(exc),
                "wall_time_s": time.perf_counter() - tic}
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    # a scene run from the cache carries the wall time of the run that made it
    wall = counts.pop("wall_time_s", time.perf_counter() - tic)
    key = {k: (float(v) if v is not None else None) for k, v in key.items()}
    if not _finite(key):
        return {"outcome": "failed", "message": f"non-finite result {key}", "wall_time_s": wall}
    return {"outcome": "converged", "key": key, "counts": counts, "note": note, "wall_time_s": wall}


def build(only=None, solvers=("fem", "lattice")):
    """Run the cases (all, or those named in `only`, whose rows then replace the ones already
    in stability.json) for `solvers` (a solver left out keeps its cell of the committed row) and
    write the matrix after each."""
    path = os.path.join(REPORTS, "data", "stability.json")
    unknown = set(only or ()) - {c[0] for c in CASES}
    if unknown:
        raise SystemExit(f"unknown case(s) {sorted(unknown)}; allowed: {[c[0] for c in CASES]}")
    provenance = Provenance()
    before = read_json(path) if only and os.path.exists(path) else {"rows": []}
    rows = {r["case"]: r for r in before["rows"]}
    for case, description, runners in CASES:
        if only and case not in only:
            continue
        old = rows.get(case, {})
        row = {"case": case, "description": description,
               **{s: old[s] for s in ("fem", "lattice") if s not in solvers and s in old}}
        missing = [s for s in ("fem", "lattice") if s not in solvers and s not in row]
        if missing:
            raise SystemExit(f"case {case!r} has no {missing[0]} cell to keep: run it too")
        for solver in solvers:
            row[solver] = run_case(runners[solver], CASE_TIME_LIMITS.get(case, TIME_LIMIT))
            print(f"stability: {case} / {solver}: {row[solver]['outcome']} "
                  f"{row[solver].get('key') or row[solver].get('message')}", flush=True)
        rows[case] = row
        _write(path, rows, provenance, before)
    return _write(path, rows, provenance, before)


def _write(path, rows, provenance, before):
    """The matrix, with the provenance of this run and of the runs that made the rows kept from
    ``before`` (the file as it was read)."""
    order = [c[0] for c in CASES]
    data = {"command": COMMAND, "rows": sorted(rows.values(), key=lambda r: order.index(r["case"])),
            "note": "wall times on 2 cores shared with other jobs (inflated by contention); "
                    "scene runs reused from the cache report their first run's wall time"}
    data = provenance.update({**data, **{k: v for k, v in before.items() if k == "provenance"}})
    write_json(path, data)
    return data


def main(argv):
    """`python -m fem_vs_lattice.studies.stability [--solver fem|lattice] [CASE ...]`"""
    solvers = ("fem", "lattice")
    if argv[:1] == ["--solver"]:
        if len(argv) < 2 or argv[1] not in solvers:
            raise SystemExit(f"--solver needs one of {list(solvers)}")
        solvers, argv = (argv[1],), argv[2:]
        if not argv:
            raise SystemExit("--solver reruns named cases only: name them")
    build(argv or None, solvers)


if __name__ == "__main__":
    main(sys.argv[1:])
