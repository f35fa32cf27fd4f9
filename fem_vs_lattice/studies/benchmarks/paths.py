"""Benchmark of the path-following core: the scenes' paths with this checkout's core against an
older checkout's, side by side on the same machine.

    python -m fem_vs_lattice.studies.benchmarks.paths (--old COMMIT | --no-old) [--cases NAME,...]

Each case is one `fem-vs-lattice run` command, run in a subprocess with an empty run cache, once
with this checkout and once (unless the case says the old core is too slow to run here, or
``--no-old``) with ``COMMIT`` checked out into a temporary git worktree. Per run: wall time,
the scene's headline numbers (pull-off force, normalized pull-off, gamma fit) and the counts the
run record gives (evaluations, factorisations, Newton iterations, accepted steps). Results go to
``reports/data/paths-benchmark.json`` (written atomically after every run; a case already there
with the same commits is not run again; a case's earlier runs, of other commits, move to its
``earlier`` list); each run's full record (its jump table, its curve) is kept in
``cache/benchmarks/paths/CASE-COMMIT.json``. The machine is shared: compare counts and ratios.
The ``lattice-ordering-*`` cases time one factorisation of a lattice Hessian in SuperLU's
minimum-degree order and in the geometric nested dissection, with the entries of each one's
factors and the one `paths.lattice_indentation.lattice_ordering` chooses (fewer entries): the
uniform JKR block (200 x 100) and the graded pull-off cell of the paper's size (2032 x 1000).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, read_json, write_json

ROOT = REPOSITORY
OUT = os.path.join(ROOT, "reports", "data", "paths-benchmark.json")

SMALL_PULLOFF = ["h=2", "L=84", "H=20", "R=30", "eps=0.5", "strain=0.08", "max_depth=4.5"]

#: name -> (scene, solver, --set overrides, run the old core too)
CASES = {
    "fem-jkr-R200": ("jkr", "fem", [], True),
    "fem-jkr-R90": ("jkr", "fem", ["R=90"], True),
    "fem-jkr-R400": ("jkr", "fem", ["R=400"], False),
    "lattice-jkr-R50-100x50": ("jkr", "lattice", ["R=50", "L=100", "H=50"], True),
    "lattice-jkr-graded-R90-200x100": ("jkr", "lattice", ["R=90", "L=200", "H=100", "coarsest_spacing=8"], True),
    "fem-pulloff-small": ("pulloff", "fem", SMALL_PULLOFF + ["cells_per_wavelength=32"], True),
    "lattice-pulloff-small": ("pulloff", "lattice", SMALL_PULLOFF, True),
    "fem-pulloff-paper": ("pulloff", "fem", [], False),
    "fem-pulloff-337x30": ("pulloff", "fem", ["h=2", "L=337", "H=30", "R=1000", "eps=0.5", "strain=0.1",
                                              "max_depth=6.2", "cells_per_wavelength=32"], True),
    "lattice-jkr-R200-200x100": ("jkr", "lattice", ["L=200", "H=100"], False),
    # the cross-check's travel (reports/data/pulloff-crosscheck.json): at a travel of 10 the
    # solid rises to within rc of the arc's unbuilt part at depth 9.5 and the run refuses
    "lattice-pulloff-337x30": ("pulloff", "lattice", ["h=2", "L=337", "H=30", "R=1000", "eps=0.5",
                                                       "strain=0.1", "max_depth=6.2"], False),
}

#: the factorisation of one lattice Hessian in either ordering (`paths.lattice_indentation.lattice_ordering`)
ORDERING_CASES = ("lattice-ordering-200x100", "lattice-ordering-paper-pulloff")


def _ordering_matrix(name):
    """(lattice, free dofs, box length) of an ordering case: the JKR block's session, or the
    pull-off scene's graded bilayer on the paper's cell (h = 4, 20 fine rows, coarsest spacing 16,
    periodic in x, the bottom row held in y, as `lattice.pulloff.PulloffSession` holds it)."""
    import numpy as np

    from lattice.builders import Grading, Material, graded_bilayer
    from lattice.indent import IndentationSession
    from lattice.ties import hanging_dofs

    if name == "lattice-ordering-200x100":
        with IndentationSession(2.0, 40.0, 200.0, 0.5, 1.5, 6.0, 200, 100, max_depth=9.0, min_style="newton") as s:
            return s.session.lattice, s.session.free_dofs(), None
    L = 2032
    lattice = graded_bilayer(L, 1000, 4, Material(2.0, 40.0), Material(200.0, 4000.0), Grading(20, 16, 4))
    bottom = np.flatnonzero(lattice.positions[:, 1] == lattice.positions[:, 1].min())
    free = np.setdiff1d(np.arange(2 * lattice.n_atoms), np.union1d(2 * bottom + 1, hanging_dofs(lattice)))
    return lattice, free, float(L)


def _ordering_case(name, repeats=3):
    """Seconds and factor entries of one factorisation of the case's Hessian (its free dofs, at
    the lattice's positions, reduced on a graded lattice) with SuperLU's minimum degree of
    A^T + A and with the nested dissection, and the ordering `lattice_ordering` chooses."""
    import numpy as np
    import scipy.sparse as sp

    from fem.ordering import nested_dissection
    from lattice.hessian import stiffness_matrix
    from lattice.linalg import symmetric_lu
    from lattice.ties import Reduction

    from fem_vs_lattice.paths.lattice_indentation import lattice_ordering

    lattice, free, box = _ordering_matrix(name)
    K = Reduction(lattice, free).matrix(stiffness_matrix(lattice, lattice.positions, box))
    K = (K + 1e-8 * float(np.abs(K.diagonal()).mean()) * sp.identity(K.shape[0], format="csc")).tocsc()
    tic = time.perf_counter()
    perm = nested_dissection(K, lattice.positions[np.asarray(free) // 2])
    out = {"atoms": int(lattice.n_atoms), "dofs": int(K.shape[0]), "nested_dissection_ordering_s": time.perf_counter() - tic,
           "chosen": "minimum_degree" if lattice_ordering(lattice, free, box) is None else "nested_dissection"}
    for key, A, natural in (("minimum_degree", K, False), ("nested_dissection", K[perm][:, perm].tocsc(), True)):
        times = []
        for _ in range(repeats):
            tic = time.perf_counter()
            lu, negative = symmetric_lu(A, natural=natural)
            times.append(time.perf_counter() - tic)
        out[key] = {"factorization_s": min(times), "factor_entries": int(lu.nnz), "negative_pivots": negative}
    return out


HEADLINE = ("pull_off_force", "flat_pull_off_force", "normalized_pull_off", "gamma_fit",
            "pull_off_contact_radius")


def _commit(tree):
    return subprocess.run(["git", "-C", tree, "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()


#: where each run's full record is kept (git-ignored, regenerable by the benchmark): the data file
#: holds the headline numbers only, the records hold the jump tables to compare old and new
RECORDS = os.path.join(ROOT, "cache", "benchmarks", "paths")


def _run(tree, scene, solver, overrides, python, keep=None):
    """One scene run in ``tree`` with an empty run cache; returns the measured record's headline
    numbers and counts. ``keep``: a path the full record is copied to."""
    with tempfile.TemporaryDirectory() as runs:
        out = os.path.join(runs, "record.json")
        cmd = [python, "-m", "fem_vs_lattice", "run", scene, "--solver", solver, "--json", out]
        for o in overrides:
            cmd += ["--set", o]
        env = dict(os.environ, PYTHONPATH=tree, FEM_VS_LATTICE_RUNS=runs, OMP_NUM_THREADS="1")
        tic = time.perf_counter()
        proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - tic
        if proc.returncode != 0:
            return {"failed": proc.stderr.strip().splitlines()[-1:] or ["exit " + str(proc.returncode)],
                    "wall_time_s": wall}
        record = read_json(out)
        if keep is not None:
            os.makedirs(os.path.dirname(keep), exist_ok=True)
            write_json(keep, record)
    result, size = record["result"], record["size"]
    return {"wall_time_s": wall, **{k: result[k] for k in HEADLINE if k in result},
            "jumps": len(result.get("jumps") or result.get("force_jumps") or []), "size": size}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", help="commit of the old core (each row of the data file names the one it ran)")
    ap.add_argument("--cases", default=",".join([*CASES, *ORDERING_CASES]), help="comma-separated case names")
    ap.add_argument("--no-old", action="store_true", help="run this checkout's core only")
    ap.add_argument("--old-everywhere", action="store_true",
                    help="run the old core also on the cases where it is marked too slow")
    args = ap.parse_args(argv)
    names = [n for n in args.cases.split(",") if n]
    unknown = [n for n in names if n not in CASES and n not in ORDERING_CASES]
    if unknown:
        raise SystemExit(f"unknown case(s) {unknown}; allowed: {', '.join(CASES)}")
    if not args.no_old and not args.old:
        raise SystemExit("name the old core's commit with --old COMMIT, or run this checkout's only with --no-old")
    provenance = Provenance()
    data = read_json(OUT) if os.path.exists(OUT) else {"cases": {}}
    new_commit = _commit(ROOT)
    python = sys.executable
    worktree = None
    try:
        for name in names:
            if name in ORDERING_CASES:
                ordering = _ordering_case(name)
                data = read_json(OUT) if os.path.exists(OUT) else {"cases": {}}
                data.pop("ordering", None)         # the single case of an earlier version
                data.setdefault("orderings", {})[name] = ordering
                write_json(OUT, provenance.update(data))
                continue
            scene, solver, overrides, old_affordable = CASES[name]
            entry = (read_json(OUT) if os.path.exists(OUT) else data)["cases"].get(name, {})
            command = f"fem-vs-lattice run {scene} --solver {solver}" + "".join(f" --set {o}" for o in overrides)
            print(f"paths benchmark: {name}: {command}", file=sys.stderr, flush=True)
            if entry.get("new", {}).get("commit") != new_commit:
                if "new" in entry:       # a run of another commit is kept, not overwritten
                    entry.setdefault("earlier", []).append(entry.pop("new"))
                entry["new"] = dict(_run(ROOT, scene, solver, overrides, python,
                                         os.path.join(RECORDS, f"{name}-{new_commit}.json")), commit=new_commit)
            if (old_affordable or args.old_everywhere) and not args.no_old \
                    and entry.get("old", {}).get("commit") != args.old:
                if "old" in entry:       # an older comparison is kept, not overwritten
                    entry.setdefault("earlier", []).append(entry.pop("old"))
                if worktree is None:
                    worktree = tempfile.mkdtemp(prefix="fvl-old-core-")
                    subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", worktree, args.old],
                                   check=True, capture_output=True)
                entry["old"] = dict(_run(worktree, scene, solver, overrides, python,
                                         os.path.join(RECORDS, f"{name}-{args.old}.json")), commit=args.old)
            entry["command"] = command
            # read again before writing: another benchmark process may have added its cases
            data = read_json(OUT) if os.path.exists(OUT) else {"cases": {}}
            data["cases"][name] = entry
            data["machine"] = "2 cores, shared; OMP_NUM_THREADS=1; each run in its own process, empty run cache"
            write_json(OUT, provenance.update(data))
            print(json.dumps({name: entry}, default=str)[:400], file=sys.stderr, flush=True)
    finally:
        if worktree is not None:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", worktree], capture_output=True)
            shutil.rmtree(worktree, ignore_errors=True)


if __name__ == "__main__":
    main()
