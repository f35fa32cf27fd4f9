"""Does the FEM's normalized pull-off at the paper's size depend on how deep the cylinder went?

The paper reads its Fig. 5c as enhanced adhesion at 5 % strain (normalized pull-off above 1); the
scene's default travel (12 from 6 above the crest, contact half-width about 160) gives 0.68 there.
The paper reports a maximum contact radius around 400 in its Sec. 5.1 scene, so it may have
pressed deeper and put more wrinkles in contact. This runs the scene `pulloff` at its defaults
(h = 4, eps = 0.1, R = 2000, L = 2022, H = 1000) for each (strain, travel) of `CASES`, every
path with the same coarser depth steps `STEPS` (the default's force step, 0.2 (G gamma^2 R)^(1/3)
= 1.53 here, would take about 200 steps per path into a 20-deep indentation); jumps are still
marked at that force (`jump_force`). The travel-12 case at 5 % checks those steps against the
design curve's point (default steps, same travel).

    python -m fem_vs_lattice.studies.benchmarks.pulloff_travel

writes reports/data/pulloff-paper-travel.json: per case the strain, travel, pull-off, flat
pull-off, normalized pull-off, contacts, the largest contact half-width, the deepest compressive
force, Newton iterations and wall time. Every path is cached (the pull-off scene's path cache; the
flat path of a travel is shared by its strains), so an interrupted run resumes.
"""
from __future__ import annotations

import os
import time

from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.physics.contact import contact_jumps, max_contact_half_width
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, write_json
from fem_vs_lattice.scenes.pulloff import run_fem

ROOT = REPOSITORY
OUT = os.path.join(ROOT, "reports", "data", "pulloff-paper-travel.json")
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.pulloff_travel"
#: (strain, travel): the paper's enhanced point (5 %) at the scene's travel and twice as deep,
#: and its weakened point (10 %) twice as deep
CASES = ((0.05, 12.0), (0.05, 26.0), (0.1, 26.0))
#: fields of the path's PathControls (fem_vs_lattice.paths): force steps 5 (the pull-off forces here are 14-21), energy
#: steps 4 (12 gamma: about six units of new contact per edge), jumps marked at the default's 1.53
STEPS = {"max_force_change": 5.0, "max_energy_change": 4.0, "jump_force": 1.53}


def main():
    provenance = Provenance()
    scene = get_scene("pulloff")
    rows = []
    for strain, travel in CASES:
        p = scene.resolve("fem", {"strain": strain, "max_depth": travel})
        tic = time.perf_counter()
        result, size = run_fem(p, depth_steps=STEPS)
        approach = [f for f, ph in zip(result["curve"]["force"], result["curve"]["phase"]) if ph == "approach"]
        rows.append({"strain": strain, "travel": travel, "params": p,
                     "pull_off_force": result["pull_off_force"],
                     "flat_pull_off_force": result["flat_pull_off_force"],
                     "normalized_pull_off": result["normalized_pull_off"],
                     "max_contacts": result["max_contacts"],
                     "max_contact_half_width": max_contact_half_width(result),
                     "flat_max_contact_half_width": max_contact_half_width(result["flat"]),
                     "max_compressive_force": max(approach),
                     "contact_jumps": len(contact_jumps(result)),
                     "newton_iterations": {k: size[k]["newton_iterations"] for k in ("wrinkled", "flat")},
                     "dofs": size["dofs"],
                     "paths_from_cache": {k: size[k]["path_from_cache"] for k in ("wrinkled", "flat")},
                     "wall_time_s": time.perf_counter() - tic})
        print(f"strain {strain:g}, travel {travel:g}: normalized {result['normalized_pull_off']:.4f} "
              f"(pull-off {result['pull_off_force']:.4f}, flat {result['flat_pull_off_force']:.4f})",
              flush=True)
        write_json(OUT, {"command": COMMAND, "depth_steps": STEPS, "travels": rows,
                         "provenance": provenance.block(cached_paths=[
                             f"strain {r['strain']:g} travel {r['travel']:g} {k}"
                             for r in rows for k, hit in r["paths_from_cache"].items() if hit])})


if __name__ == "__main__":
    main()
