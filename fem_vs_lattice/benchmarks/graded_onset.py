"""Wrinkle onset of the graded lattice against the uniform one on the same domain (issue #22).

The paper's bilayer (Gs = 2, lam_s = 40, Gf = 200, lam_f = 4000, h = 2), H = 300 deep, periodic
cell L = 336: the paper's L = 337 is prime, so no coarse spacing divides it; 336 = 21 x 16 holds
the same eight wrinkles. The onset is the lattice's critical strain from the Hessian's inertia
(`lattice.wrinkle.BilayerCompression.critical_strain`, bisection to XTOL in strain), for the
uniform lattice and for graded ones (`lattice.builders.Grading`: fine rows of spacing 1 on top,
`transition_rows` rows of each spacing 2 to 8, spacing 16 below) over a range of fine rows.
Atoms and wall time (one core) of each are recorded.

Run:  python -m fem_vs_lattice.benchmarks.graded_onset [uniform] [graded]
(both by default; each part merges its cases into the record).
Writes reports/data/graded-onset.json.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from ..results import write_json

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "reports" / "data" / "graded-onset.json"
BILAYER = (2.0, 40.0, 200.0, 4000.0, 2)
L, H = 336, 300
XTOL = 1e-8
COARSEST = 16
#: (fine_rows, transition_rows) of the graded cases
GRADINGS = ((5, 4), (10, 4), (20, 4), (40, 4), (10, 2), (20, 2), (10, 8), (20, 8))
COMMAND = "python -m fem_vs_lattice.benchmarks.graded_onset"


def onset_case(grading) -> dict:
    """Critical strain, atoms and wall time of one lattice (None: the uniform one)."""
    from lattice.wrinkle import BilayerCompression

    tic = time.perf_counter()
    with BilayerCompression(*BILAYER, L, H, min_style="newton", grading=grading) as cell:
        e_c, _ = cell.critical_strain(xtol=XTOL)
        atoms = cell.atoms
    case = {"atoms": atoms, "critical_strain": float(e_c), "wall_time_s": time.perf_counter() - tic}
    if grading is not None:
        case.update(fine_rows=grading.fine_rows, transition_rows=grading.transition_rows,
                    coarsest_spacing=grading.coarsest_spacing)
    return case


def main(parts):
    from lattice.builders import Grading

    record = json.loads(OUT.read_text()) if OUT.exists() else {}
    record.update(command=COMMAND, L=L, H=H, bilayer=dict(zip(("Gs", "lam_s", "Gf", "lam_f", "h"),
                                                              BILAYER)), xtol=XTOL)
    if "uniform" in parts:
        record["uniform"] = onset_case(None)
        print(f"uniform: {record['uniform']}", file=sys.stderr)
    if "graded" in parts:
        graded = []
        for fine, transition in GRADINGS:
            case = onset_case(Grading(fine, COARSEST, transition))
            print(f"graded: {case}", file=sys.stderr)
            graded.append(case)
        record["graded"] = graded
    if "uniform" in record:
        reference = record["uniform"]["critical_strain"]
        for case in record.get("graded", []):
            case["relative_error"] = case["critical_strain"] / reference - 1.0
    write_json(OUT, record)


if __name__ == "__main__":
    main(sys.argv[1:] or ("uniform", "graded"))
