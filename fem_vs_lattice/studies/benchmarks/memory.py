"""Peak memory of a lattice session plus one factorisation of its Hessian, at two sizes: the data
behind `fem_vs_lattice.memory.BYTES_PER_ATOM`.

Each size runs in its own process (a clean peak): a block of nx x ny elements (the JKR scene's
material) relaxed by LAMMPS CG, its Hessian (`lattice.hessian.stiffness_matrix`) factorised by
SuperLU in symmetric mode, as the Newton minimiser does. Peak resident memory (ru_maxrss) above
the interpreter's baseline, the factors' non-zeros and the time are recorded.

    python -m fem_vs_lattice.studies.benchmarks.memory

writes reports/data/memory-benchmark.json.
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time

from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import DATA, write_json

SIZES = ((200, 100), (400, 200))
OUT = os.path.join(DATA, "memory-benchmark.json")


def _peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def measure(nx, ny) -> dict:
    """One size, in this process (see the module docstring)."""
    import numpy as np
    from scipy.sparse.linalg import splu

    from lattice.builders import Material, block
    from lattice.engine import LatticeSession
    from lattice.hessian import stiffness_matrix

    base = _peak_mb()
    lattice = block(nx, ny, Material(2.0, 40.0))
    with LatticeSession(lattice, min_style="cg", force_tolerance=1e-6) as s:
        s.minimize()
        x = s.positions()
    K = stiffness_matrix(lattice, x).tocsc()
    free = np.arange(2, K.shape[0])          # two pinned coordinates make it definite
    start = time.perf_counter()
    lu = splu(K[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options=dict(SymmetricMode=True))
    seconds = time.perf_counter() - start
    peak = _peak_mb() - base
    return {"nx": nx, "ny": ny, "atoms": lattice.n_atoms, "peak_mb": peak,
            "bytes_per_atom": peak * 2**20 / lattice.n_atoms,
            "factor_nonzeros": int(lu.L.nnz + lu.U.nnz), "factorisation_s": seconds}


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--one":
        print(json.dumps(measure(int(sys.argv[2]), int(sys.argv[3]))))
        return 0
    provenance = Provenance()
    cases = []
    for nx, ny in SIZES:
        out = subprocess.run([sys.executable, "-m", "fem_vs_lattice.studies.benchmarks.memory", "--one",
                              str(nx), str(ny)], capture_output=True, text=True, check=True)
        cases.append(json.loads(out.stdout.strip().splitlines()[-1]))
        print(cases[-1], file=sys.stderr)
    write_json(OUT, {"command": "python -m fem_vs_lattice.studies.benchmarks.memory", "cases": cases,
                     "provenance": provenance.block()})
    print(f"written {os.path.normpath(OUT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
