"""Helpers shared by the report's sections: tables, number formats, figures, run records."""
from __future__ import annotations

import collections
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (re-exported for the sections)

from fem_vs_lattice.studies.runs import cached_run  # noqa: E402
from fem_vs_lattice.scenes.registry import get_scene  # noqa: E402
from fem_vs_lattice.results import REPORTS, read_json, write_figure  # noqa: E402

PAPER = {"wrinkle_strain": 0.024, "wrinkle_wavelength": 41.11, "gamma_fit": 1.76,
         # Sec. 5.1 (R = 2000, h = 2, strain 0.15): "the maximum contact radius is around 400"
         "pulloff_max_contact_radius": 400.0}


def side_of_one(normalized):
    """+1 for an enhanced pull-off (normalized above 1), -1 for a weakened one, 0 at exactly 1:
    two readings straddle 1 where their sides multiply to -1."""
    return (normalized > 1) - (normalized < 1)


def rel(a, b):
    return f"{(a - b) / b:+.1%}" if a is not None and b not in (None, 0) else "-"


def fmt(v, digits=4):
    return "-" if v is None else f"{v:.{digits}g}"


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def save(fig, where, name):
    fig.tight_layout()
    write_figure(fig, os.path.join(where, name))
    plt.close(fig)


def load_record(name):
    path = os.path.join(REPORTS, "data", f"{name}.json")
    return read_json(path) if os.path.exists(path) else None


def run_quick(scene, solver, overrides):
    """A small scene of the quick report, through the cache (the solver's own overrides only)."""
    rec = cached_run(scene, solver, get_scene(scene).overrides_for(solver, overrides))
    print(f"report: {scene}/{solver} done ({rec['wall_time_s']:.0f} s)", flush=True)
    return rec


def run_command(scene, overrides, solver="SOLVER", data_file=None):
    """The command line that makes a run of `scene` with `overrides` (writing the committed
    record reports/data/`data_file`.json if given)."""
    command = f"fem-vs-lattice run {scene} --solver {solver} " + " ".join(f"--set {k}={v}" for k, v in overrides.items())
    if data_file is None:
        return command
    return command.rstrip() + f" --json reports/data/{data_file}.json"


def code_versions(pts):
    """One sentence: the FEM code versions (the run cache's hash of the sources, `code_version`)
    the curve's points were made with, so that a curve assembled from several is seen as such."""
    counts = collections.Counter(rec.get("code_version") or "not recorded" for rec in pts)
    if not counts:
        return ""
    return ("\nCode version of the points (`code_version`, the run cache's hash of the FEM's "
            "sources): " + ", ".join(f"`{v}` ({n} point{'s' if n > 1 else ''})" for v, n in counts.items())
            + ".\n")
