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

from fem_vs_lattice.report import (first_page, graded, jkr, ladder, paths, provenance, pulloff, stability, summary,
                                   wrinkle)
from fem_vs_lattice.studies.runs import cached_run
from fem_vs_lattice.physics.references import uniaxial_plane_strain
from fem_vs_lattice.report.tools import REPORTS, table
from fem_vs_lattice.results import write_text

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


#: the detail pages, in order: (file, title, section); each ``section(quick, where) -> str``
#: reads committed run records (or, quick, runs small scenes through the cache) and writes its
#: figures into ``where``, beside the page
PAGES = (
    ("wrinkle.md", "wrinkling", lambda quick, where: wrinkle.section(quick, where)),
    ("jkr.md", "JKR", lambda quick, where: jkr.section(quick, where)),
    ("pulloff.md", "pull-off", lambda quick, where: pulloff.section(quick, where)),
    ("ladders.md", "error against run time", lambda quick, where: ladder.section(quick, where)),
    ("stability.md", "stability on extreme cases", lambda quick, where: stability.section(quick, where)),
    ("graded.md", "graded lattice", lambda quick, where: graded.section(quick, where)),
    ("paths.md", "path-following core", lambda quick, where: paths.section(quick, where)),
    ("patch-test.md", "patch test", lambda quick, where: _uniaxial_section()),
    ("all-numbers.md", "every headline number", lambda quick, where: summary.section(quick, where)),
    ("provenance.md", "provenance of the data files", lambda quick, where: provenance.section(quick, where)),
)


def _benchmarks(quick):
    prefix = "../" if quick else ""
    return ("\n## Solver benchmarks\n\n"
            f"- FEM locking and convergence: [{prefix}fem-locking.md]({prefix}fem-locking.md)\n"
            f"- FEM time per Newton iteration: [{prefix}fem-timing.md]({prefix}fem-timing.md)\n"
            f"- LAMMPS minimisers: [{prefix}lattice-minimizers.md]({prefix}lattice-minimizers.md)\n")


def build_report(quick=False) -> str:
    """Write the detail pages, then the first page (`first_page`) that links them; returns
    the first page's path. Each page is written atomically."""
    where = os.path.join(REPORTS, "quick") if quick else REPORTS
    os.makedirs(where, exist_ok=True)
    flag = " --quick" if quick else ""
    for name, title, section in PAGES:
        text = section(quick, where)
        # a section opens with its own "## " heading: the page's title replaces it
        body = text.split("\n", 1)[1] if text.startswith("## ") else text
        heading = text.split("\n", 1)[0][3:] if text.startswith("## ") else title
        write_text(os.path.join(where, name), f"# {heading}\n\n[First page](REPORT.md) · regenerate: "
               f"`fem-vs-lattice report{flag}`\n{body}")
    title = "Quick comparison report (small scenes)" if quick else "fem_vs_lattice comparison report"
    text = (f"# {title}\n\nRegenerate: `fem-vs-lattice report{flag}`.\n\n"
            + first_page.page(quick, [(name, t) for name, t, _ in PAGES])
            + _benchmarks(quick) + "\n## Software\n\n" + _versions())
    path = os.path.join(where, "REPORT.md")
    write_text(path, text)
    return path
