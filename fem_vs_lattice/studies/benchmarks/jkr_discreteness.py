"""Why does the lattice's JKR pull-off exceed the FEM's on the same domain? Cheap measurements.

A small case of the scene `jkr` (R = 50 on a 100 x 50 block, indenting to max_depth = 4,
everything else the scene's defaults, i.e. the paper's eps, sigma, rc, G, lam) is run by both solvers with one setting changed at a time:

- ``lattice``: the scene's lattice run (published registry: the lowest indenter particle on a
  column; CG to a largest force component of ``ftol`` = 1e-5; `paths.indentation.depth_controls` defaults).
- ``lattice-registry-0.5``: the indenter's axis shifted by half a spacing (particles near the
  contact above the hollows between columns).
- ``lattice-ftol-1e-6``: minimiser tolerance 10x tighter.
- ``lattice-fine-steps``: depth steps 4x finer (force-change and trend tolerances / 4, smallest
  step 0.0025).
- ``lattice-max-depth-9``: indented to depth 9 (the scene's default) instead of 4: does the
  deepest point change the pinned retraction?
- ``fem``: the scene's FEM run (registry-averaged law); ``fem-registry-0`` / ``fem-registry-0.5``:
  the FEM with the fixed-registry law of the lattice (`adhesion.lattice_adhesion_law(registry=s)`),
  so the registry's effect is measured without the lattice's other features.

Every case records pull-off force and contact half-width, the Eq. 4 fit of gamma over all contact
points and separately over approach and retraction (`scenes.jkr.branch_gamma_fits`: their
difference measures contact-edge pinning), sizes and wall time, and its curve. The cases
``lattice`` and ``fem`` also write their snapshots (LAMMPS dump with per-atom stress, VTU files)
to artefacts/jkr-snapshots/ for `fem_vs_lattice.studies.benchmarks.jkr_snapshots`.

    python -m fem_vs_lattice.studies.benchmarks.jkr_discreteness [CASE ...]   (default: all cases)

updates those cases in reports/data/jkr-discreteness.json.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import replace

from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
from fem_vs_lattice.paths.indentation import depth_controls
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, read_json, write_json
from fem_vs_lattice.scenes.jkr import branch_gamma_fits, run_fem, run_lattice

ROOT = REPOSITORY
PATH = os.path.join(ROOT, "reports", "data", "jkr-discreteness.json")
#: the baseline cases also write their snapshots (LAMMPS dump, VTU) here, for `jkr_snapshots`
SNAPSHOTS = os.path.join(ROOT, "artefacts", "jkr-snapshots")
#: max_depth 4: about 1.5 past pull-in; deeper only adds (costly) lattice steps, the contact at
#: pull-in is already wider than at pull-off
SMALL = {"R": 50.0, "L": 100, "H": 50, "max_depth": 4.0}
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.jkr_discreteness"


def _fine_steps():
    """The lattice's default depth steps with the smallest step and the force resolutions a
    quarter of theirs."""
    p = get_scene("jkr").resolve("lattice", SMALL)
    d = depth_controls("lattice", p["G"], lattice_adhesion_law(p["eps"], p["sigma"], p["rc"]).gamma, p["R"])
    return replace(d, tolerance=d.tolerance / 4, max_force_change=d.max_force_change / 4,
                   max_force_deviation=d.max_force_deviation / 4, jump_force=d.jump_force / 4)


def _law(registry):
    p = get_scene("jkr").resolve("fem", SMALL)
    return lattice_adhesion_law(p["eps"], p["sigma"], p["rc"], registry=registry)


#: case -> (solver, scene overrides on top of SMALL, runner keyword options as a thunk)
CASES = {
    "lattice": ("lattice", {}, lambda: {"dump_path": os.path.join(SNAPSHOTS, "lattice.dump")}),
    "lattice-registry-0.5": ("lattice", {}, lambda: {"registry_shift": 0.5}),
    "lattice-ftol-1e-6": ("lattice", {"ftol": 1e-6}, dict),
    "lattice-fine-steps": ("lattice", {}, lambda: {"controls": _fine_steps()}),
    "lattice-max-depth-9": ("lattice", {"max_depth": 9.0}, dict),
    "fem": ("fem", {}, lambda: {"vtu_dir": os.path.join(SNAPSHOTS, "fem")}),
    "fem-registry-0": ("fem", {}, lambda: {"law": _law(0.0)}),
    "fem-registry-0.5": ("fem", {}, lambda: {"law": _law(0.5)}),
}


def run_case(name):
    solver, overrides, options = CASES[name]
    p = get_scene("jkr").resolve(solver, {**SMALL, **overrides})
    runner = run_lattice if solver == "lattice" else run_fem
    os.makedirs(SNAPSHOTS, exist_ok=True)
    tic = time.perf_counter()
    result, size, out = runner(p, progress=None, **options())
    wall = time.perf_counter() - tic
    keep = ("pull_off_force", "pull_off_depth", "pull_off_contact_radius", "gamma_predicted", "jumps",
            "gamma_fit", "eq5_pull_off_force", "eq6_pull_off_contact_radius", "curve")
    return {"solver": solver, "params": p, "options": sorted(options()),
            **{k: result[k] for k in keep}, "gamma_fit_branches": branch_gamma_fits(result, p["G"], p["R"]),
            "size": size, "wall_time_s": wall, "snapshots": out["snapshots"]}


def main(argv=None):
    names = list(argv if argv is not None else sys.argv[1:]) or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise SystemExit(f"unknown case(s) {unknown}; allowed: {', '.join(CASES)}")
    provenance = Provenance()
    for name in names:
        case = run_case(name)
        print(f"{name}: pull-off {case['pull_off_force']:.4f} a {case['pull_off_contact_radius']:.3f} "
              f"gamma fit {case['gamma_fit_branches']} wall {case['wall_time_s']:.0f} s", flush=True)
        # read just before writing: other cases may be running in another process
        record = (read_json(PATH) if os.path.exists(PATH)
                  else {"command": COMMAND, "case_parameters": SMALL, "cases": {}})
        record["cases"][name] = case
        write_json(PATH, provenance.update(record))


if __name__ == "__main__":
    main()
