"""Wrinkling onset beyond the paper's one case: Gf/Gs in {30, 100, 1000, 10000} x h in {2, 4}.

For each case (Gs = 2, lam = 20 G in both layers):

* Eq. 3 (an incompressible half space under a thin plate);
* ``fem``: the minimum of the FEM neutral-stability curve on a deep body, H = max(300, 4 lambda),
  where the depth no longer matters (wrinkle_depth.py: 0.03 % between H = 300 and 60 at the
  paper's case);
* ``lattice``: the strain where the lattice's own Hessian on a periodic cell of one wavelength Lc
  (whole lattice spacings) first loses positive definiteness (bisection on its inertia to a
  relative 1e-4, 5e-4 on the largest cells), for integer Lc around the FEM's wavelength, the minimum located by a parabola
  through the lowest three; depth H_lat = max(30, lambda) rows, capped at MAX_LATTICE_DEPTH (the
  factorisation of a 375 x 375 cell takes about a minute here, and bisection needs ~10 per cell);
* ``fem_same_geometry``: the FEM critical strain of the lattice's best cell (same Lc, same H_lat),
  the like-for-like check of the lattice.

Run:  python -m fem_vs_lattice.studies.benchmarks.wrinkle_sweep
Writes reports/data/wrinkle-sweep.json (after every case).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from fem.wrinkle import cell_critical_strain, neutral_stability_curve
from lattice.wrinkle import BilayerCompression

from fem_vs_lattice.physics.references import wrinkle_onset_strain, wrinkle_wavelength
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, write_json

ROOT = Path(REPOSITORY)
GS = 2.0
RATIOS = (30, 100, 1000, 10000)
THICKNESSES = (2, 4)
MAX_LATTICE_DEPTH = 120
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.wrinkle_sweep"


def lattice_cell_onset(bilayer, Lc, H, guess):
    """Critical strain of the flat lattice cell Lc x H: bisection on the inertia of its Hessian,
    from a bracket around `guess`, to a relative 1e-4 (5e-4 on cells over 2e4 atoms, whose
    factorisations take 10 s and more here). Returns (strain, factorisations)."""
    rtol = 1e-4 if Lc * H < 20000 else 5e-4
    with BilayerCompression(*bilayer, Lc, H) as cell:
        count = 0

        def unstable(e):
            nonlocal count
            count += 1
            return cell.negative_eigenvalue_count(e) > 0

        lo, hi = 0.9 * guess, 1.1 * guess
        while unstable(lo):
            lo, hi = 0.8 * lo, lo
        while not unstable(hi):
            lo, hi = hi, 1.25 * hi
        while hi - lo > rtol * lo:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
        return 0.5 * (lo + hi), count


def lattice_onset(bilayer, H, wavelength, guess):
    """Minimum over integer cell lengths of the lattice critical strain (parabola through the
    lowest three, spaced by about 6 % of the wavelength)."""
    step = max(1, int(round(0.06 * wavelength)))
    center = int(round(wavelength))
    eps, factorizations = {}, 0

    def at(Lc):
        nonlocal factorizations
        if Lc not in eps:
            eps[Lc], n = lattice_cell_onset(bilayer, Lc, H, guess)
            factorizations += n
            print(f"    lattice Lc={Lc} H={H}: {eps[Lc]:.6g}", flush=True)
        return eps[Lc]

    for Lc in (center - step, center, center + step):
        at(Lc)
    while True:  # walk downhill until the lowest point has a neighbour on each side
        best = min(eps, key=eps.get)
        if best == min(eps):
            at(best - step)
        elif best == max(eps):
            at(best + step)
        else:
            break
    x = np.array([best - step, best, best + step], float)
    y = np.array([eps[int(v)] for v in x])
    a, b, c = np.polyfit(x, y, 2)
    Lc_min = float(-b / (2 * a))
    e_min = float(np.polyval([a, b, c], Lc_min))
    return {"critical_strain": e_min, "wavelength_reference": Lc_min,
            "wavelength": Lc_min * (1 - e_min), "best_cell": int(best),
            "best_cell_critical_strain": float(eps[best]), "H": H,
            "cells": {str(k): v for k, v in sorted(eps.items())}, "factorizations": factorizations}


def case(ratio, h):
    Gf = ratio * GS
    bilayer = (GS, 20 * GS, Gf, 20 * Gf, h)
    eq_e, eq_l = wrinkle_onset_strain(GS, Gf), wrinkle_wavelength(h, GS, Gf)
    tic = time.perf_counter()
    H_fem = max(300.0, 4 * eq_l)
    onset = neutral_stability_curve(*bilayer, H_fem, np.linspace(0.6, 1.6, 9) * eq_l)
    fem = {"critical_strain": onset["critical_strain"],
           "wavelength_reference": onset["wavelength_reference"],
           "wavelength": onset["wavelength"], "H": H_fem, "curve": onset["curve"]}
    print(f"  fem: {fem['critical_strain']:.6g} at Lc {fem['wavelength_reference']:.2f}", flush=True)
    H_lat = int(min(MAX_LATTICE_DEPTH, max(30, round(eq_l))))
    lat = lattice_onset(bilayer, H_lat, fem["wavelength_reference"], fem["critical_strain"])
    same = cell_critical_strain(*bilayer, float(H_lat), float(lat["best_cell"]))
    return {"Gf_over_Gs": ratio, "h": h, "Gs": GS, "Gf": Gf, "lam_s": 20 * GS, "lam_f": 20 * Gf,
            "eq3": {"critical_strain": eq_e, "wavelength": eq_l},
            "fem": fem, "lattice": lat,
            "fem_same_geometry": {"L": lat["best_cell"], "H": H_lat, "critical_strain": float(same)},
            "wall_time_s": time.perf_counter() - tic}


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ratios", type=float, nargs="+", default=RATIOS, help="Gf/Gs values")
    args = ap.parse_args(argv)
    ratios = [int(r) if float(r).is_integer() else r for r in args.ratios]
    command = COMMAND + ("" if tuple(ratios) == RATIOS else " --ratios " + " ".join(map(str, ratios)))
    out = ROOT / "reports" / "data" / "wrinkle-sweep.json"
    provenance = Provenance()
    cases = []
    for ratio in ratios:
        for h in THICKNESSES:
            print(f"Gf/Gs={ratio} h={h}", flush=True)
            cases.append(case(ratio, h))
            c = cases[-1]
            print(f"  eq3 {c['eq3']['critical_strain']:.6g}  fem {c['fem']['critical_strain']:.6g}  "
                  f"lattice {c['lattice']['critical_strain']:.6g}  fem same geometry "
                  f"{c['fem_same_geometry']['critical_strain']:.6g}  ({c['wall_time_s']:.0f} s)", flush=True)
            write_json(out, {"command": command, "cases": cases,
                             "note": "wall times measured with other jobs sharing the two cores",
                             "provenance": provenance.block()})


if __name__ == "__main__":
    main()
