"""Error against run time (issue #7 item 1): ladders of resolutions of both solvers on the
`wrinkle` onset, on `jkr` pull-off and on `pulloff` (wrinkled), each run's error against the
closed form (where there is one) and against the converged FEM, with its wall time and size.

Scenes (small, so the whole ladder is a few tens of CPU-minutes):
  * wrinkle onset at the paper's parameters (Gf/Gs = 100, h = 2; FEM body depth H = 300): the
    onset strain only, no post-buckling path. References: Eq. 3 and the finest FEM rung.
  * jkr at R = 50 on a 100 x 50 block (eps = 0.5, indenter 6 above, travel 4.5): the pull-off
    force. References: Eq. 5 with the predicted gamma, and the finest FEM rung on the same
    domain (a rung on another domain is compared with the finest FEM on that domain).
  * pulloff on the small cross-check scene (84 x 20, h = 2, R = 30, eps = 0.5, strain 0.08,
    travel 4.5): the wrinkled pull-off force. No closed form: reference the finest FEM rung.

Knobs: what each scene exposes goes through `studies.runs.cached_run` with scene overrides (lattice
ftol, domain L x H, minimiser); the others (FEM mesh size near the surface / contact, element
order and formulation, depth-step tolerance; lattice depth steps; wrinkle cell and bisection
tolerance) call the solver libraries directly, cached here by the same key scheme. Element order:
P2 (the solvers' default, mixed Taylor-Hood or displacement) against P1 (displacement only) on
the same meshes. A finished rung is reused whatever code
version made it (see `_finished`): the ladder's records span the edits made meanwhile. The lattice wrinkle onset is the root
of the flat state's Hessian inertia (Newton on a column, no minimiser): its knobs are the cell
(L, H) and the bisection tolerance; ftol and strain steps do not enter it.

`python -m fem_vs_lattice.studies.ladder [wrinkle|jkr ...]` runs what is missing (finished rungs come from
the cache) and writes reports/data/ladder-<scene>.json after every rung. Wall times are measured
on a 2-core machine shared with other jobs: inflated, and noisy.
"""
from __future__ import annotations

import glob
import os
import sys

import numpy as np

from fem.files import READ_ERRORS, say_unreadable

from fem_vs_lattice import store
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.store import code_version, run_key
from fem_vs_lattice.studies.runs import cached_run
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.physics.references import jkr_pull_off_force, wrinkle_onset_strain, wrinkle_wavelength
from fem_vs_lattice.results import REPORTS
from fem_vs_lattice.results import read_json, write_json
from fem_vs_lattice.scenes.cases import CROSSCHECK_FEM, JKR_LADDER, PAPER_BILAYER, PULLOFF_SMALL

COMMAND = "python -m fem_vs_lattice.studies.ladder"
THRESHOLDS = (0.01, 0.05, 0.10)

WRINKLE, JKR, PULLOFF = PAPER_BILAYER, JKR_LADDER, PULLOFF_SMALL
WRINKLE_FEM_H = 300
FIXED = {"wrinkle": WRINKLE, "jkr": JKR, "pulloff": PULLOFF}

# Rungs: (solver, route, knobs). route "scene": knobs are scene overrides (cached_run);
# "library": knobs of the direct solver call below. The rung marked reference=True is the
# converged FEM of its domain.
WRINKLE_RUNGS = (
    ("fem", "library", dict(cells_per_wavelength=8, film_layers=2, growth=1.5, bulk_size=80.0)),
    ("fem", "library", dict(cells_per_wavelength=12, film_layers=2, growth=1.4, bulk_size=40.0)),
    ("fem", "library", dict(cells_per_wavelength=16, film_layers=2, growth=1.25, bulk_size=40.0)),
    ("fem", "library", dict()),                                   # the solver's default mesh
    ("fem", "library", dict(H=60)),                               # shallow body, default mesh
    ("fem", "library", dict(H=150)),
    ("fem", "library", dict(cells_per_wavelength=48, film_layers=3, growth=1.2, bulk_size=20.0)),
    ("fem", "library", dict(cells_per_wavelength=64, film_layers=4, growth=1.15, bulk_size=20.0,
                            reference=True)),
    # element order at fixed mesh: the default mesh in P2 and P1 displacement elements (against
    # the default P2 mixed), the reference mesh and two finer ones in P1
    ("fem", "library", dict(formulation="displacement", degree=2)),
    ("fem", "library", dict(formulation="displacement", degree=1)),
    ("fem", "library", dict(cells_per_wavelength=64, film_layers=4, growth=1.15, bulk_size=20.0,
                            formulation="displacement", degree=1)),
    ("fem", "library", dict(cells_per_wavelength=128, film_layers=8, growth=1.1, bulk_size=20.0,
                            formulation="displacement", degree=1)),
    ("fem", "library", dict(cells_per_wavelength=256, film_layers=16, growth=1.1, bulk_size=20.0,
                            formulation="displacement", degree=1)),
    ("lattice", "library", dict(L=42, H=10, xtol=1e-4)),
    ("lattice", "library", dict(L=42, H=20, xtol=1e-4)),
    ("lattice", "library", dict(L=42, H=30, xtol=1e-4)),
    ("lattice", "library", dict(L=42, H=40, xtol=1e-4)),
    ("lattice", "library", dict(L=42, H=80, xtol=1e-4)),
    ("lattice", "library", dict(L=42, H=60, xtol=1e-3)),
    ("lattice", "library", dict(L=42, H=60, xtol=1e-4)),
    ("lattice", "library", dict(L=42, H=60, xtol=1e-6)),
    ("lattice", "library", dict(L=84, H=60, xtol=1e-4)),
    ("lattice", "library", dict(L=168, H=60, xtol=1e-4)),
    ("lattice", "library", dict(L=337, H=60, xtol=1e-4)),
    ("lattice", "library", dict(L=42, H=120, xtol=1e-4)),
)

JKR_RUNGS = (
    ("fem", "library", dict(contact_size=2.0, growth=1.5, max_force_change=3.0)),
    ("fem", "library", dict(contact_size=1.0, growth=1.4, max_force_change=3.0)),
    ("fem", "scene", dict()),                                     # the scene's default mesh/steps
    ("fem", "library", dict(contact_size=1.0, growth=1.4)),
    ("fem", "library", dict(contact_size=0.5, growth=1.25)),
    ("fem", "library", dict(contact_size=0.5, growth=1.25, formulation="displacement")),
    # element order at fixed mesh: P1 against the P2 displacement rung above, and finer ones
    ("fem", "library", dict(contact_size=0.5, growth=1.25, formulation="displacement", degree=1)),
    ("fem", "library", dict(contact_size=0.25, growth=1.2, formulation="displacement", degree=1)),
    ("fem", "library", dict(contact_size=0.125, growth=1.15, formulation="displacement", degree=1)),
    ("fem", "library", dict(contact_size=0.25, growth=1.2, max_force_change=0.5, reference=True)),
    ("fem", "library", dict(L=200, H=100, contact_size=0.5, growth=1.25, reference=True)),
    ("fem", "library", dict(L=140, H=70, contact_size=0.5, growth=1.25, reference=True)),
    # the lattice rungs relax the depth steps by CG (the library's default; the scene's is newton)
    ("lattice", "scene", dict(ftol=1e-3, min_style="cg")),
    ("lattice", "scene", dict(ftol=1e-4, min_style="cg")),
    ("lattice", "scene", dict(ftol=1e-5, min_style="cg")),
    ("lattice", "scene", dict(ftol=1e-6, min_style="cg")),
    ("lattice", "scene", dict(ftol=1e-4)),                        # the scene's default: Newton
    ("lattice", "library", dict(ftol=1e-5, step_initial=0.5, step_max=1.0, max_force_deviation=0.5)),
    ("lattice", "library", dict(ftol=1e-5, tolerance=0.0025)),
    ("lattice", "scene", dict(L=140, H=70, ftol=1e-5, min_style="cg")),
)

# FEM knobs: the cell mesh of fem.pulloff (cells_per_wavelength x intervals per wrinkle, else
# the fewest that keep top elements within max_aspect film rows, but at least 32; film_layers
# rows through the film; rows growing by growth with depth); the two scene rungs are the
# scene's default 16 per wavelength (set for the paper's R = 2000) and the cross-check scenes'
# 32, both with film_layers=2, growth=1.25. Lattice knobs: the scene's minimiser tolerance,
# minimiser and depth-step controls.
PULLOFF_RUNGS = (
    ("fem", "library", dict(cells_per_wavelength=12, film_layers=2, growth=1.5)),
    ("fem", "library", dict(cells_per_wavelength=16, film_layers=2, growth=1.4)),
    ("fem", "scene", dict()),                                     # the scene's default, 16
    ("fem", "scene", dict(CROSSCHECK_FEM)),                       # the cross-check scenes' mesh
    ("fem", "library", dict(film_layers=3, max_aspect=1.4, growth=1.2)),
    ("fem", "library", dict(film_layers=4, max_aspect=1.4, growth=1.15, reference=True)),
    ("lattice", "scene", dict(ftol=1e-3)),
    ("lattice", "scene", dict()),                                 # ftol 1e-4, Newton
    ("lattice", "scene", dict(ftol=1e-5)),
    ("lattice", "scene", dict(min_style="cg")),
    ("lattice", "scene", dict(min_step=0.02, force_deviation=0.5)),
    ("lattice", "scene", dict(force_deviation=0.02)),
)

RUNGS = {"wrinkle": WRINKLE_RUNGS, "jkr": JKR_RUNGS, "pulloff": PULLOFF_RUNGS}


# ---------------------------------------------------------------------------------- one rung
def _wrinkle_fem(k):
    from fem.wrinkle import neutral_stability_curve

    mesh = {m: k[m] for m in ("cells_per_wavelength", "film_layers", "growth", "bulk_size") if m in k}
    H = k.get("H", WRINKLE_FEM_H)
    guess = wrinkle_wavelength(WRINKLE["h"], WRINKLE["Gs"], WRINKLE["Gf"])
    # the scene's scan of cell lengths (fem_vs_lattice.scenes.wrinkle)
    out = neutral_stability_curve(*WRINKLE.values(), H, np.linspace(0.6, 1.6, 9) * guess,
                                  formulation=k.get("formulation", "mixed"), degree=k.get("degree", 2),
                                  **mesh)
    return ({"critical_strain": out["critical_strain"], "wavelength": out["wavelength"]},
            {"dofs": out["dofs"], "cells_per_wavelength": out["cells_per_wavelength"],
             "evaluations": out["evaluations"], "H": H})


def _wrinkle_lattice(k):
    from lattice.wrinkle import BilayerCompression

    from fem_vs_lattice.physics.surface import dominant_wave_count

    with BilayerCompression(*WRINKLE.values(), k["L"], k["H"]) as cell:
        e_c, mode = cell.critical_strain(xtol=k["xtol"])
        n = dominant_wave_count(cell.lattice.positions[cell.top, 0], mode[cell.top, 1], k["L"])
        return ({"critical_strain": e_c, "wavelength": k["L"] * (1 - e_c) / n, "n_waves": n},
                {"atoms": cell.atoms, "force_evaluations": cell.onset_force_evaluations})


def _jkr_fem(k):
    from fem.indent import IndentationMesh

    from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
    from fem_vs_lattice.paths.indentation import depth_controls
    from fem_vs_lattice.scenes.jkr import run_fem

    p = get_scene("jkr").resolve("fem", {**JKR, **{n: k[n] for n in ("L", "H") if n in k}})
    mesh = IndentationMesh(contact_size=k["contact_size"], growth=k["growth"])
    law = lattice_adhesion_law(p["eps"], p["sigma"], p["rc"])
    controls = depth_controls("fem", p["G"], law.gamma, p["R"],
                              **({"max_force_change": k["max_force_change"]} if k.get("max_force_change") else {}))
    result, size, _ = run_fem(p, mesh=mesh, controls=controls, formulation=k.get("formulation", "mixed"),
                              degree=k.get("degree", 2), vtu_dir=None, progress=None)
    return ({"pull_off_force": result["pull_off_force"]},
            {"dofs": size["dofs"], "newton_iterations": size["newton_iterations"],
             "accepted_steps": size["accepted_steps"]})


def _jkr_lattice(k):
    from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
    from fem_vs_lattice.paths.indentation import depth_controls
    from fem_vs_lattice.scenes.jkr import run_lattice

    p = get_scene("jkr").resolve("lattice", {**JKR, "L": k.get("L", JKR["L"]), "H": k.get("H", JKR["H"]),
                                             "ftol": k["ftol"]})
    law = lattice_adhesion_law(p["eps"], p["sigma"], p["rc"])
    controls = depth_controls("lattice", p["G"], law.gamma, p["R"], initial=k.get("step_initial", 0.25),
                              max=k.get("step_max", 0.5),
                              **{key: k[key] for key in ("tolerance", "max_force_deviation") if key in k})
    result, size, _ = run_lattice(p, controls=controls, dump_path=None, progress=None)
    return ({"pull_off_force": result["pull_off_force"]},
            {"atoms": size["atoms"], "force_evaluations": size["force_evaluations"],
             "accepted_steps": size["accepted_steps"]})


def _pulloff_fem(k):
    from fem_vs_lattice.scenes.pulloff import run_fem

    mesh = {m: k[m] for m in ("cells_per_wavelength", "film_layers", "max_aspect", "growth",
                              "bulk_size") if m in k}
    result, size = run_fem(get_scene("pulloff").resolve("fem", PULLOFF), wrinkle_mesh=mesh)
    return ({q: result[q] for q in ("pull_off_force", "flat_pull_off_force", "normalized_pull_off")},
            {"dofs": size["dofs"], "newton_iterations": sum(size[n]["newton_iterations"]
                                                            for n in ("wrinkled", "flat"))})


LIBRARY = {("wrinkle", "fem"): _wrinkle_fem, ("wrinkle", "lattice"): _wrinkle_lattice,
           ("jkr", "fem"): _jkr_fem, ("jkr", "lattice"): _jkr_lattice,
           ("pulloff", "fem"): _pulloff_fem}


def _scene_overrides(scene, knobs):
    """Scene overrides of a rung on the scene route (jkr and pulloff rungs)."""
    base = ({"R": JKR["R"], "L": JKR["L"], "H": JKR["H"], "max_depth": JKR["max_depth"]}
            if scene == "jkr" else PULLOFF)
    return {**base, **knobs}


def _same_scene_params(record, params):
    """A scene record made with `params`. A jkr / pulloff record without the lattice parameter
    min_style was made when CG was the only minimiser of the depth steps: it is matched as
    min_style="cg"."""
    made = record.get("params")
    if made is not None and "min_style" in params and "min_style" not in made:
        made = {**made, "min_style": "cg"}
    return made == params and "result" in record


def _finished(prefix, same):
    """The newest record in the runs folder named `prefix`-* for which `same(record)` holds.

    A finished rung is reused whatever code version made it (each record names its version):
    the other engineers' edits of fem/ and lattice/ would otherwise restart the whole ladder
    on every resume."""
    best = None
    for path in glob.glob(os.path.join(store.root(), f"{prefix}-*.json")):
        try:
            rec = read_json(path)
        except READ_ERRORS as exc:
            say_unreadable(path, f"{type(exc).__name__}: {exc}", "passed over")
            continue
        if same(rec) and (best is None or os.path.getmtime(path) > best[0]):
            best = (os.path.getmtime(path), rec)
    return None if best is None else best[1]


def _scene_rung_time(rec):
    """A scene rung's wall time: the run's, unless one of its paths came from the path cache
    (`scenes.pulloff`, shared with any run of the same path), when the run did not pay for it
    and its time is the sum of its paths' own times, which each path keeps from when it was
    computed."""
    paths = [v for v in rec["size"].values() if isinstance(v, dict) and "path_from_cache" in v]
    if any(path["path_from_cache"] for path in paths):
        return sum(path["wall_time_s"] for path in paths)
    return rec["wall_time_s"]


def run_rung(scene, solver, route, knobs):
    """(result, size, wall_time_s, reused) of one rung, from a finished record when there is
    one (``reused``: it was)."""
    knobs = {k: v for k, v in knobs.items() if k != "reference"}
    if route == "scene":
        params = get_scene(scene).resolve(solver, _scene_overrides(scene, knobs))
        rec = _finished(f"{scene}-{solver}", lambda r: _same_scene_params(r, params))
        reused = rec is not None
        if rec is None:
            rec = cached_run(scene, solver, params)
            reused = rec["provenance"]["from_cache"]
        return rec["result"], rec["size"], _scene_rung_time(rec), reused
    fixed = FIXED[scene]
    rec = _finished(f"ladder-{scene}-{solver}",
                    lambda r: r.get("knobs") == knobs and r.get("fixed") == fixed and "result" in r)
    reused = rec is not None
    if rec is None:
        provenance = Provenance()
        result, size = LIBRARY[(scene, solver)](knobs)
        block = provenance.block(from_cache=False)
        rec = {"scene": scene, "solver": solver, "knobs": knobs, "fixed": fixed, "result": result,
               "size": size, "wall_time_s": block["wall_time_s"],
               "code_version": code_version(solver), "provenance": block}
        write_json(os.path.join(store.root(), f"ladder-{scene}-{solver}-"
                                f"{run_key('ladder-' + scene, solver, {**fixed, **knobs})}.json"), rec)
    return rec["result"], rec["size"], rec["wall_time_s"], reused


# ---------------------------------------------------------------------------------- errors
def _value(scene, result):
    return result["critical_strain" if scene == "wrinkle" else "pull_off_force"]


def _domain(scene, knobs):
    if scene in ("jkr", "pulloff"):
        return (knobs.get("L", FIXED[scene]["L"]), knobs.get("H", FIXED[scene]["H"]))
    return None      # the onset of a half space: one reference for every wrinkle rung


def closed_form(scene):
    """(name, value) of the scene's closed form; (None, None) for the pull-off of a wrinkled
    surface, which has none: its rungs are measured against the converged FEM only."""
    if scene == "pulloff":
        return None, None
    if scene == "wrinkle":
        return "Eq. 3", wrinkle_onset_strain(WRINKLE["Gs"], WRINKLE["Gf"])
    from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
    gamma = lattice_adhesion_law(JKR["eps"], JKR["sigma"], JKR["rc"]).gamma
    return "Eq. 5", float(jkr_pull_off_force(JKR["G"], JKR["R"], gamma))


def cheapest(points, key):
    """Per solver and threshold: the cheapest rung (wall time) with error below it, or None."""
    out = {}
    for solver in ("fem", "lattice"):
        out[solver] = {}
        for t in THRESHOLDS:
            ok = [p for p in points if p["solver"] == solver and p.get(key) is not None
                  and p[key] <= t and not (key == "error_fem" and p["reference"])]
            best = min(ok, key=lambda p: p["wall_time_s"]) if ok else None
            out[solver][f"{t:.0%}"] = None if best is None else {
                "label": best["label"], "error": best[key], "wall_time_s": best["wall_time_s"]}
    return out


def label(solver, route, knobs):
    """The rung's name: solver, route, and for the FEM the element (order and formulation, the
    libraries' default P2 mixed when the knobs do not say), then the other knobs."""
    element = ""
    if solver == "fem":
        element = f"P{knobs.get('degree', 2)} {knobs.get('formulation', 'mixed')}, "
    hidden = ("reference", "degree", "formulation") if solver == "fem" else ("reference",)
    text = ", ".join(f"{k}={v}" for k, v in knobs.items() if k not in hidden)
    return f"{solver} {'scene ' if route == 'scene' else ''}{element}{text or 'default'}"


def build(scene):
    """Every rung (run or from the cache), errors, cheapest runs; writes ladder-<scene>.json
    with its provenance (the rungs reused from finished records as ``from_cache``)."""
    name, exact = closed_form(scene)
    provenance = Provenance()
    done, reused = [], []
    for solver, route, knobs in RUNGS[scene]:
        try:
            result, size, wall, from_cache = run_rung(scene, solver, route, knobs)
        except Exception as exc:  # a rung that fails is recorded with its message, not hidden
            print(f"ladder {scene}: {label(solver, route, knobs)} FAILED: {exc}", flush=True)
            done.append({"solver": solver, "route": route, "knobs": knobs,
                         "label": label(solver, route, knobs), "failed": f"{type(exc).__name__}: {exc}",
                         "reference": bool(knobs.get("reference")), "wall_time_s": None})
            continue
        done.append({"solver": solver, "route": route, "knobs": knobs, "label": label(solver, route, knobs),
                     "value": _value(scene, result), "result": result, "size": size,
                     "wall_time_s": wall, "reference": bool(knobs.get("reference"))})
        reused += [done[-1]["label"]] if from_cache else []
        print(f"ladder {scene}: {done[-1]['label']}: {done[-1]['value']:.6g} in {wall:.1f} s", flush=True)
        _write(scene, name, exact, done, provenance.block(from_cache=reused))
    return _write(scene, name, exact, done, provenance.block(from_cache=reused))


def _write(scene, name, exact, done, provenance):
    fem_ref = {_domain(scene, p["knobs"]): p["value"]
               for p in done if p["reference"] and "value" in p}
    for p in done:
        if "value" not in p:
            continue
        p["error_closed_form"] = None if exact is None else abs(p["value"] / exact - 1)
        ref = fem_ref.get(_domain(scene, p["knobs"]))
        p["error_fem"] = None if ref is None else abs(p["value"] / ref - 1)
    ok = [p for p in done if "value" in p]
    data = {
        "scene": scene,
        "command": COMMAND + f" {scene}",
        "quantity": "critical_strain" if scene == "wrinkle" else "pull_off_force",
        "fixed": {**WRINKLE, "H_fem": WRINKLE_FEM_H} if scene == "wrinkle" else FIXED[scene],
        "closed_form": None if exact is None else {"name": name, "value": exact},
        "fem_converged": [{"domain": list(d) if d else None, "value": v} for d, v in fem_ref.items()],
        "points": done,
        "cheapest_closed_form": cheapest(ok, "error_closed_form"),
        "cheapest_fem": cheapest(ok, "error_fem"),
        "note": "wall times measured on 2 cores shared with other jobs (inflated by contention)",
        "provenance": provenance,
    }
    write_json(os.path.join(REPORTS, "data", f"ladder-{scene}.json"), data)
    return data


def main(argv=None):
    scenes = (argv if argv is not None else sys.argv[1:]) or list(RUNGS)
    for s in scenes:
        if s not in RUNGS:
            raise SystemExit(f"unknown ladder scene {s!r}; allowed: {', '.join(RUNGS)}")
        build(s)


if __name__ == "__main__":
    main()
