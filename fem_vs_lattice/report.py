"""`fem-vs-lattice report [--quick]`: the comparison report, from runs of the project's own code.

Full report: reports/REPORT.md from the committed run records in reports/data/ (each made by the
command written next to it); the patch test is run (cached) on the spot. Quick report:
reports/quick/REPORT.md from small scenes run (and cached) on the spot, a few minutes in all.
The report reads run records only, never a solver's internals.
"""
from __future__ import annotations

import os
import platform
from importlib import metadata

from fem.files import write_atomic

from . import (report_jkr, report_ladder, report_paths, report_pulloff, report_stability, report_summary,
               report_wrinkle)
from .cache import cached_run
from .references import uniaxial_plane_strain
from .report_tools import REPORTS, table

def _versions():
    rows = [(name, metadata.version(dist)) for name, dist in
            (("LAMMPS (wheel)", "lammps"), ("scikit-fem", "scikit-fem"), ("numpy", "numpy"),
             ("scipy", "scipy"))]
    rows.append(("cores", os.cpu_count()))
    rows.append(("python / machine", f"{platform.python_version()} / {platform.machine()}"))
    return table(["software", "version"], rows)


def _uniaxial_section():
    rows = []
    for solver, lam in (("lattice", 40.0), ("fem", 40.0), ("fem", 2e5)):
        for stretch in (0.7, 1.3):
            rec = cached_run("uniaxial", solver, {"lam": lam, "stretch": stretch})
            exact = uniaxial_plane_strain(2.0, lam, stretch)
            err = max(abs(rec["result"][k] / exact[k] - 1) for k in ("lateral_stretch", "nominal_stress"))
            rows.append((solver, lam, stretch, f"{rec['result']['nominal_stress']:.10g}",
                         f"{exact['nominal_stress']:.10g}", f"{err:.1e}", f"{rec['wall_time_s']:.2f}"))
    return ("## Patch test: uniaxial plane strain\n\n"
            "Both solvers must be exact for a homogeneous state. Command: "
            "`fem-vs-lattice run uniaxial --solver SOLVER --set stretch=S --set lam=LAM`.\n\n"
            + table(["solver", "lam", "stretch", "P_xx", "exact P_xx", "max rel. error", "wall (s)"], rows))


#: the sections after the versions and the patch test, in order; each module's
#: ``section(quick, where) -> str`` reads committed run records (or, quick, runs small scenes
#: through the cache) and writes its figures into ``where``
SECTIONS = (report_wrinkle, report_jkr, report_pulloff, report_ladder, report_stability, report_paths)


def build_report(quick=False) -> str:
    where = os.path.join(REPORTS, "quick") if quick else REPORTS
    os.makedirs(where, exist_ok=True)
    title = "Quick comparison report (small scenes)" if quick else "fem_vs_lattice comparison report"
    text = (f"# {title}\n\nRegenerate: `fem-vs-lattice report{' --quick' if quick else ''}`.\n\n"
            + report_summary.section(quick, where) + "\n"
            + _versions() + "\n" + _uniaxial_section() + "\n"
            + "".join(mod.section(quick, where) + "\n" for mod in SECTIONS)
            + "## Solver benchmarks\n\n- FEM locking and convergence: `../fem-locking.md`\n"
              "- FEM time per Newton iteration: `../fem-timing.md`\n"
              "- LAMMPS minimisers: `../lattice-minimizers.md`\n")
    if not quick:
        text = text.replace("`../", "`")
    path = os.path.join(where, "REPORT.md")
    write_atomic(path, lambda fh: fh.write(text.encode()))
    return path
