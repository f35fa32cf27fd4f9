"""Does the depth of the bilayer change the wrinkling onset? FEM neutral-stability study.

For the paper's bilayer (Gs = 2, lam_s = 40, Gf = 200, lam_f = 4000, h = 2) and body heights
H = 300 (the paper's), 100, 60, 30 (the lattice's reduced depth):

* ``free_wavelength``: minimum of the neutral-stability curve eps_c(Lc) (any wavelength allowed):
  onset strain, reference and deformed wavelength;
* ``paper_cell``: the geometry the solvers actually run, the periodic cell L = 337, which allows
  only the wavelengths 337 / n: the critical strain of each n in N_WAVES and the lowest of them
  (with H = 30 this is the lattice's exact geometry).

Run:  python -m fem_vs_lattice.studies.benchmarks.wrinkle_depth
Writes reports/data/wrinkle-depth-fem.json.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from fem.wrinkle import cell_critical_strain, neutral_stability_curve

from fem_vs_lattice.physics.references import wrinkle_onset_strain, wrinkle_wavelength
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, write_json

ROOT = Path(REPOSITORY)
BILAYER = dict(Gs=2.0, lam_s=40.0, Gf=200.0, lam_f=4000.0, h=2.0)
DEPTHS = (300, 100, 60, 30)
L = 337
N_WAVES = (7, 8, 9)
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.wrinkle_depth"


def depth_case(H):
    b = BILAYER
    guess = wrinkle_wavelength(b["h"], b["Gs"], b["Gf"])
    tic = time.perf_counter()
    onset = neutral_stability_curve(*b.values(), H, np.linspace(0.6, 1.6, 9) * guess)
    cell = {n: float(cell_critical_strain(*b.values(), H, L / n)) for n in N_WAVES}
    n_min = min(cell, key=cell.get)
    return {
        "H": H,
        "free_wavelength": {"critical_strain": onset["critical_strain"],
                            "wavelength_reference": onset["wavelength_reference"],
                            "wavelength": onset["wavelength"],
                            "curve": onset["curve"]},
        "paper_cell": {"L": L, "critical_strain_by_n_waves": {str(n): e for n, e in cell.items()},
                       "n_waves": n_min, "critical_strain": cell[n_min],
                       "wavelength_reference": L / n_min,
                       "wavelength": L * (1 - cell[n_min]) / n_min},
        "wall_time_s": time.perf_counter() - tic,
    }


def main():
    provenance = Provenance()
    cases = []
    for H in DEPTHS:
        cases.append(depth_case(H))
        c = cases[-1]
        print(f"H={H}: free onset {c['free_wavelength']['critical_strain']:.6f} at Lc "
              f"{c['free_wavelength']['wavelength_reference']:.3f}; L=337 cell n={c['paper_cell']['n_waves']} "
              f"{c['paper_cell']['critical_strain']:.6f} ({c['wall_time_s']:.0f} s)", flush=True)
    b = BILAYER
    record = {"command": COMMAND, "params": b, "depths": list(DEPTHS),
              "eq3": {"critical_strain": wrinkle_onset_strain(b["Gs"], b["Gf"]),
                      "wavelength": wrinkle_wavelength(b["h"], b["Gs"], b["Gf"])},
              "cases": cases,
              "note": "wall times measured with other jobs sharing the two cores",
              "provenance": provenance.block()}
    write_json(ROOT / "reports" / "data" / "wrinkle-depth-fem.json", record)


if __name__ == "__main__":
    main()
