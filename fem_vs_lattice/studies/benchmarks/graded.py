"""The graded lattice against the uniform one on the same domain (issue #22).

``onset``: wrinkle onset of the paper's bilayer (Gs = 2, lam_s = 40, Gf = 200, lam_f = 4000,
h = 2), H = 300 deep, periodic cell L = 336: the paper's L = 337 is prime, so no coarse spacing
divides it; 336 = 21 x 16 holds the same eight wrinkles. The onset is the lattice's critical
strain from the Hessian's inertia (`lattice.wrinkle.BilayerCompression.critical_strain`, bisection
to XTOL in strain), for the uniform lattice and for graded ones (`lattice.builders.Grading`: fine
rows of spacing 1 on top, `transition_rows` rows of each spacing 2 to 8, spacing 16 below) over a
range of fine rows.

``jkr``: the lattice JKR path (`fem_vs_lattice.paths.indentation.lattice_indentation`) of R = 90
on the 200 x 100 block, graded (spacing 1 in the top JKR_GRADING.fine_rows rows, coarsest 8:
200 = 25 x 8), against the uniform lattice's record of the same parameters
(reports/data/jkr-lattice-R90-200x100.json; the uniform path takes about 15 minutes here, so it
is read, not rerun). A graded path that stops (no LAMMPS minimiser behind Newton and L-BFGS)
is recorded with where it stopped and the pull-off it had reached.

``onset-pulloff``: the same onset on the pull-off scene's bilayer (h = 4) in the paper's cell,
1000 deep, 2032 long (2022 = 2 x 1011 allows no coarse spacing above 2; 2032 = 127 x 16, and
L / (Eq. 3's wavelength) is 25.1 against 2022's 25.0), graded to spacing 16 with
PULLOFF_FINE_ROWS fine rows; the record states the waves of each critical mode. The uniform
lattice (2 million atoms) does not fit here: the fine rows are chosen by the convergence of the
onset as they double.

Atoms and wall time (one core) of every case are recorded.

Run:  python -m fem_vs_lattice.studies.benchmarks.graded [onset-uniform] [onset-graded] [jkr]
[onset-pulloff] (the first three by default; each part replaces its own entries in the record).
Writes reports/data/graded-lattice.json.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, write_json

ROOT = Path(REPOSITORY)
OUT = ROOT / "reports" / "data" / "graded-lattice.json"
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.graded"
BILAYER = (2.0, 40.0, 200.0, 4000.0, 2)
L, H = 336, 300
XTOL = 1e-8
COARSEST = 16
#: (fine_rows, transition_rows) of the graded onset cases
GRADINGS = ((5, 4), (10, 4), (20, 4), (40, 4), (10, 2), (20, 2), (10, 8), (20, 8))
JKR_UNIFORM = ROOT / "reports" / "data" / "jkr-lattice-R90-200x100.json"
#: (fine_rows, coarsest_spacing, transition_rows) of the graded JKR block
JKR_GRADING = (20, 8, 4)
#: the pull-off scene's bilayer (h = 4) and cell, graded to PULLOFF_COARSEST below the fine rows
PULLOFF_BILAYER, PULLOFF_L, PULLOFF_H, PULLOFF_COARSEST = (2.0, 40.0, 200.0, 4000.0, 4), 2032, 1000, 16
PULLOFF_FINE_ROWS = (10, 20, 40)


def onset_case(grading, bilayer=BILAYER, length=L, height=H) -> dict:
    """Critical strain, waves of the critical mode in the cell, atoms and wall time of one
    lattice (None: the uniform one)."""
    from lattice.wrinkle import BilayerCompression

    from fem_vs_lattice.physics.surface import dominant_wave_count

    tic = time.perf_counter()
    with BilayerCompression(*bilayer, length, height, min_style="newton", grading=grading) as cell:
        e_c, mode = cell.critical_strain(xtol=XTOL)
        atoms = cell.atoms
        n_waves = dominant_wave_count(cell.lattice.positions[cell.top, 0], mode[cell.top, 1], length)
    case = {"atoms": atoms, "critical_strain": float(e_c), "n_waves": n_waves,
            "wall_time_s": time.perf_counter() - tic}
    if grading is not None:
        case.update(fine_rows=grading.fine_rows, transition_rows=grading.transition_rows,
                    coarsest_spacing=grading.coarsest_spacing)
    return case


def jkr_case() -> dict:
    """The graded JKR path with the uniform record's parameters, beside that record."""
    from lattice.builders import Grading

    from lattice.indent import IndentationSession

    from fem_vs_lattice.paths.indentation import IndentationFailed, lattice_indentation
    from fem_vs_lattice.paths.measures import pull_off_index

    uniform = json.loads(JKR_UNIFORM.read_text())
    p = uniform["params"]
    grading = Grading(*JKR_GRADING)
    tic = time.perf_counter()
    failure = None
    try:
        out = lattice_indentation(p["G"], p["lam"], p["R"], p["eps"], p["sigma"], p["rc"],
                                  p["L"], p["H"], initial_gap=p["initial_gap"],
                                  max_depth=p["max_depth"], force_tolerance=p["ftol"],
                                  min_style="newton", grading=grading, keep_surfaces=False)
    except IndentationFailed as exc:   # the record of what was reached, and where it stopped
        out, failure = exc.result, str(exc)
    wall = time.perf_counter() - tic
    with IndentationSession(p["G"], p["lam"], p["R"], p["eps"], p["sigma"], p["rc"], p["L"],
                            p["H"], max_depth=p["max_depth"], min_style="newton",
                            grading=grading) as s:
        atoms = s.atoms
    c = out["curve"]
    i = pull_off_index(c["force"], c["phase"])
    graded = {"fine_rows": JKR_GRADING[0], "coarsest_spacing": JKR_GRADING[1],
              "transition_rows": JKR_GRADING[2], "atoms": atoms,
              "pull_off_force": -float(c["force"][i]), "pull_off_depth": float(c["depth"][i]),
              "last_depth": float(c["depth"][-1]), "failure": failure, "wall_time_s": wall}
    reference = uniform["result"]["pull_off_force"]
    return {"params": p,
            "uniform": {"source": str(JKR_UNIFORM.relative_to(ROOT)),
                        "atoms": uniform["size"]["atoms"], "pull_off_force": reference,
                        "pull_off_depth": uniform["result"]["pull_off_depth"],
                        "wall_time_s": uniform["wall_time_s"]},
            "graded": graded,
            "relative_error": graded["pull_off_force"] / reference - 1.0}


def main(parts):
    from lattice.builders import Grading

    provenance = Provenance()
    record = json.loads(OUT.read_text()) if OUT.exists() else {}
    record["command"] = COMMAND
    onset = record.setdefault("onset", {})
    onset.update(L=L, H=H, bilayer=dict(zip(("Gs", "lam_s", "Gf", "lam_f", "h"), BILAYER)),
                 xtol=XTOL)
    if "onset-uniform" in parts:
        onset["uniform"] = onset_case(None)
        print(f"onset, uniform: {onset['uniform']}", file=sys.stderr)
    if "onset-graded" in parts:
        onset["graded"] = []
        for fine, transition in GRADINGS:
            onset["graded"].append(onset_case(Grading(fine, COARSEST, transition)))
            print(f"onset, graded: {onset['graded'][-1]}", file=sys.stderr)
    if "uniform" in onset:
        for case in onset.get("graded", []):
            case["relative_error"] = case["critical_strain"] / onset["uniform"]["critical_strain"] - 1.0
    if "jkr" in parts:
        record["jkr"] = jkr_case()
        print(f"jkr: {record['jkr']['graded']}", file=sys.stderr)
    if "onset-pulloff" in parts:
        onset_pulloff(record, provenance)
    write_json(OUT, provenance.update(record))


def onset_pulloff(record, provenance):
    """The onset on the pull-off cell for each of PULLOFF_FINE_ROWS, written after each band (an
    hour or more each at 40 fine rows here): a band already in the record, computed by the same
    lattice code, is taken from it, so a stopped run resumes at the band it was on. Until the
    deepest band is in, the record says ``complete: false`` and each band's change is against the
    deepest band so far."""
    from lattice.builders import Grading

    from fem_vs_lattice.store import code_version

    version = code_version("lattice")
    done = {c["fine_rows"]: c for c in record.get("onset_pulloff", {}).get("graded", [])
            if c.get("code_version") == version}
    cases = []
    for fine in PULLOFF_FINE_ROWS:
        case = done.get(fine)
        if case is None:
            case = onset_case(Grading(fine, PULLOFF_COARSEST, 4), PULLOFF_BILAYER, PULLOFF_L, PULLOFF_H)
            case["code_version"] = version
            print(f"onset, pull-off cell: {case}", file=sys.stderr)
        cases.append(case)
        for c in cases:   # against the deepest fine band so far
            c["change_from_finest"] = c["critical_strain"] / cases[-1]["critical_strain"] - 1.0
        record["onset_pulloff"] = {"L": PULLOFF_L, "H": PULLOFF_H, "xtol": XTOL,
                                   "bilayer": dict(zip(("Gs", "lam_s", "Gf", "lam_f", "h"), PULLOFF_BILAYER)),
                                   "graded": cases, "complete": len(cases) == len(PULLOFF_FINE_ROWS)}
        write_json(OUT, provenance.update(record))


if __name__ == "__main__":
    main(sys.argv[1:] or ("onset-uniform", "onset-graded", "jkr"))
