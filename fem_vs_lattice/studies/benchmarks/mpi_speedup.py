"""Speed-up of a LAMMPS lattice minimisation on 2 MPI ranks over 1 (`run --np 2`), measured.

Problem: the bump relaxation of `lattice_minimizers` (substrate block n x n, top row pushed down
by a smooth bump, CG) for a fixed number of CG iterations (the force tolerance is set out of
reach, so both rank counts do the same work and the minimiser's stop does not depend on
round-off). Each size runs on 1 and 2 ranks alternately, `repeats` times, through the same
launcher as `run --np` (one BLAS thread per rank); the 1-minute load average of the machine is
recorded next to every run, because other jobs sharing the cores inflate wall times.

    python -m fem_vs_lattice.studies.benchmarks.mpi_speedup
writes reports/data/mpi-speedup.json and reports/mpi-speedup.md.
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile

from lattice import mpi_world

from fem_vs_lattice.mpi_launch import available_cores, relaunch
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import read_json, write_json, write_text
from fem_vs_lattice.studies.benchmarks.lattice_minimizers import REPORTS, relax_bump

COMMAND = "python -m fem_vs_lattice.studies.benchmarks.mpi_speedup"
#: (block size n, CG iterations): 22,801 and 90,601 atoms
CASES = ((150, 2000), (300, 1000))


def _one_run(n, iterations, out):
    """On every rank of one launch; rank 0 writes the measurement to `out`."""
    row = relax_bump(n, "cg", 1e-300, max_iterations=iterations)
    if mpi_world.rank() == 0:
        write_json(out, {**row, "ranks": mpi_world.size()})


def measure(n, iterations, ranks):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "row.json")
        load_before = os.getloadavg()[0]
        code = relaunch(["--one-run", str(n), str(iterations), out], ranks,
                        module="fem_vs_lattice.studies.benchmarks.mpi_speedup")
        if code != 0:
            raise RuntimeError(f"the {ranks}-rank run of n = {n} exited with code {code}")
        row = read_json(out)
    row["wall_per_force_evaluation_ms"] = 1e3 * row["wall_time_s"] / row["force_evaluations"]
    row["load_1min_before"] = load_before
    row["load_1min_after"] = os.getloadavg()[0]
    print(row, flush=True)
    return row


def main(repeats=3):
    if available_cores() < 2:
        raise SystemExit("the speed-up on 2 ranks needs 2 cores")
    provenance = Provenance()
    runs, summary = [], []
    for n, iterations in CASES:
        rows = {1: [], 2: []}
        for _ in range(repeats):
            for ranks in (1, 2):
                rows[ranks].append(measure(n, iterations, ranks))
        runs += rows[1] + rows[2]
        best = {r: min(x["wall_per_force_evaluation_ms"] for x in rows[r]) for r in rows}
        median = {r: statistics.median(x["wall_per_force_evaluation_ms"] for x in rows[r]) for r in rows}
        summary.append({"atoms": rows[1][0]["atoms"], "iterations": iterations,
                        "ms_per_force_evaluation_best": best, "ms_per_force_evaluation_median": median,
                        "speedup_best": best[1] / best[2], "speedup_median": median[1] / median[2],
                        "load_1min_range": [min(x["load_1min_before"] for x in rows[1] + rows[2]),
                                            max(x["load_1min_after"] for x in rows[1] + rows[2])]})
    write_json(os.path.join(REPORTS, "data", "mpi-speedup.json"),
               {"command": COMMAND, "cores": available_cores(), "repeats": repeats,
                "summary": summary, "runs": runs, "provenance": provenance.block()})
    lines = ["# LAMMPS on 2 MPI ranks: measured speed-up", "",
             f"Bump relaxation (CG, fixed iteration count) of `lattice_minimizers`, 1 and 2 ranks "
             f"of the mpich wheel alternately, {repeats} times each. Command: `{COMMAND}`.",
             "Other jobs shared the machine's 2 cores: the 1-minute load average is given; "
             "wall times and speed-ups are inflated/deflated by it.", "",
             "| atoms | CG iterations | ms / force evaluation, 1 rank (best, median) | "
             "2 ranks (best, median) | speed-up (best, median) | load average (1 min) |",
             "|---|---|---|---|---|---|"]
    for s in summary:
        b, m = s["ms_per_force_evaluation_best"], s["ms_per_force_evaluation_median"]
        lines.append(f"| {s['atoms']} | {s['iterations']} | {b[1]:.2f}, {m[1]:.2f} | "
                     f"{b[2]:.2f}, {m[2]:.2f} | {s['speedup_best']:.2f}, {s['speedup_median']:.2f} | "
                     f"{s['load_1min_range'][0]:.1f} to {s['load_1min_range'][1]:.1f} |")
    write_text(os.path.join(REPORTS, "mpi-speedup.md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one-run", nargs=3, metavar=("N", "ITERATIONS", "OUT"),
                        help="(internal) one measurement, on the ranks of one launch")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if args.one_run:
        _one_run(int(args.one_run[0]), int(args.one_run[1]), args.one_run[2])
    else:
        main(args.repeats)
