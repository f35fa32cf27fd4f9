"""What does the FEM's saddle check cost on a paper-size pull-off point?

Every equilibrium a depth step accepts is checked for negative directions of the energy Hessian
(``fem.indent._Advance._stable``): a secant or tangent start can converge onto the unstable
branch between two stable ones. The count comes free from the last factorisation of a Newton run
(its LDL^T inertia); where that run gave none (a shifted last iteration, or zero iterations), the
check factorises the tangent once more. This times those extra counts on the scene's default
point (h = 4, strain 0.1, eps 0.1, R = 2000, L = 2022, H = 1000): the compression and both paths
are computed (fresh path and cell caches in a temporary folder), with the check wrapped to count
and time the extra factorisations. The wrapper adds nothing to the solve: it calls the same
``unstable_directions`` the check would.

    python -m fem_vs_lattice.benchmarks.pulloff_saddle_check

writes reports/data/pulloff-saddle-check-cost.json: the checks (one per converged Newton run of a
depth step, accepted or not), how many needed an extra factorisation, their time, and the paths'
steps and wall times.
"""
from __future__ import annotations

import os
import tempfile
import time
from unittest import mock

from fem import indent

from ..registry import get_scene
from ..results import write_json
from .. import scene_pulloff

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
OUT = os.path.join(ROOT, "reports", "data", "pulloff-saddle-check-cost.json")
COMMAND = "python -m fem_vs_lattice.benchmarks.pulloff_saddle_check"


class _TimedCheck:
    """Counts the checks and times the extra inertia counts, then defers to the check itself."""

    def __init__(self):
        self.checks, self.extra, self.extra_s = 0, 0, 0.0
        self._original = indent._Advance._stable

    def __call__(self, advance, state, iterations, min_J, unstable):
        self.checks += 1
        if unstable is None:
            tic = time.perf_counter()
            unstable = advance.solver.unstable_directions(state)
            self.extra += 1
            self.extra_s += time.perf_counter() - tic
        return self._original(advance, state, iterations, min_J, unstable)

    def counts(self):
        return {"checks": self.checks, "extra_factorisations": self.extra, "extra_time_s": self.extra_s}


def main():
    p = get_scene("pulloff").resolve("fem", {})
    timed = _TimedCheck()
    # fresh path and cell caches (the compression computed too), and the check wrapped
    with tempfile.TemporaryDirectory() as runs, mock.patch.dict(os.environ, FEM_VS_LATTICE_RUNS=runs), \
            mock.patch.object(scene_pulloff, "CACHE", os.path.join(runs, "pulloff")), \
            mock.patch.object(indent._Advance, "_stable", lambda self, *args: timed(self, *args)):
        tic = time.perf_counter()
        result, size = scene_pulloff.run_fem(p)
        wall = time.perf_counter() - tic
    total = timed.counts()
    write_json(OUT, {
        "command": COMMAND, "params": p, "wall_time_s": wall, "dofs": size["dofs"],
        "normalized_pull_off": result["normalized_pull_off"],
        "paths": {k: {f: size[k][f] for f in ("accepted_steps", "rejected_steps", "newton_iterations", "wall_time_s")}
                  for k in ("wrinkled", "flat")},
        **total})
    print(f"{total['extra_factorisations']} of {total['checks']} checks needed an extra factorisation: "
          f"{total['extra_time_s']:.1f} s of the point's {wall:.0f} s; written to {OUT}")


if __name__ == "__main__":
    main()
