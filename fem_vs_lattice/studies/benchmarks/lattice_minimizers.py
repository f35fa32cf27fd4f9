"""Which LAMMPS minimiser for the quasi-static lattice steps? Measured, not assumed.

Problem: a substrate block (G = 2, lam = 40), bottom row held, top row pushed down by a smooth
bump u_y = -d sin^2(pi x / L) with d = L/20 and held; the interior relaxes from a start guess
in which the bump fades linearly with depth (a non-homogeneous field like an indentation). Each minimiser runs to a tolerance on the
largest force component; iterations, force evaluations and wall time are recorded.

    python -m fem_vs_lattice.studies.benchmarks.lattice_minimizers
writes reports/data/lattice-minimizers.json and reports/lattice-minimizers.md.
"""
from __future__ import annotations

import os
import time

import numpy as np

from lattice.builders import Material, block
from lattice.engine import LatticeSession, MinimizationFailed

from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPORTS, write_json, write_text



def relax_bump(n, min_style, ftol, max_iterations=200000):
    lat = block(n, n, Material(2.0, 40.0))
    with LatticeSession(lat, min_style=min_style) as s:
        s.hold("bottom")
        s.hold("top")
        # the bump fades linearly with depth in the start guess, so no element starts inverted
        x = lat.positions.copy()
        x[:, 1] -= n / 20 * np.sin(np.pi * x[:, 0] / n) ** 2 * x[:, 1] / n
        s.set_positions(x)
        start = time.perf_counter()
        try:
            stats = s.minimize(force_tolerance=ftol, max_iterations=max_iterations)
            outcome = "converged"
        except MinimizationFailed as exc:
            stats, outcome = exc.stats, f"stopped: {exc.stats.stopping_criterion}"
        wall = time.perf_counter() - start
    return {"atoms": lat.n_atoms, "min_style": min_style, "ftol": ftol, "outcome": outcome,
            "iterations": stats.iterations, "force_evaluations": stats.force_evaluations,
            "max_force": stats.max_force, "energy": stats.energy, "wall_time_s": wall}


def main():
    provenance = Provenance()
    rows = []
    # at 1e5 atoms only cg and hftn: at 1e4 FIRE already needs 20x the force evaluations of CG
    # and steepest descent stops at the iteration cap
    for n, styles in ((100, ("cg", "fire", "hftn", "sd")), (316, ("cg", "hftn"))):
        for style in styles:
            row = relax_bump(n, style, 1e-6, max_iterations=50000)
            print(row, flush=True)
            rows.append(row)
    write_json(os.path.join(REPORTS, "data", "lattice-minimizers.json"),
               {"command": "python -m fem_vs_lattice.studies.benchmarks.lattice_minimizers", "runs": rows,
                "provenance": provenance.block()})
    lines = ["# LAMMPS minimisers on the lattice", "",
             "Bump problem (see `fem_vs_lattice/studies/benchmarks/lattice_minimizers.py`), tolerance on the "
             "largest force component. Command: `python -m fem_vs_lattice.studies.benchmarks.lattice_minimizers`.",
             "", "| atoms | min_style | outcome | iterations | force evaluations | max force | energy | wall time (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['atoms']} | {r['min_style']} | {r['outcome']} | {r['iterations']} | "
                     f"{r['force_evaluations']} | {r['max_force']:.2e} | {r['energy']:.8g} | "
                     f"{r['wall_time_s']:.2f} |")
    write_text(os.path.join(REPORTS, "lattice-minimizers.md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
