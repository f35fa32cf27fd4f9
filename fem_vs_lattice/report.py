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

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .cache import cached_run  # noqa: E402
from .registry import get_scene  # noqa: E402
from .references import (jkr_force, uniaxial_plane_strain, wrinkle_onset_strain,  # noqa: E402
                         wrinkle_wavelength)
from .results import read_json  # noqa: E402

REPORTS = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reports"))
PAPER = {"wrinkle_strain": 0.024, "wrinkle_wavelength": 41.11, "gamma_fit": 1.76}

#: small scenes of the quick report (a few minutes on two cores)
QUICK = {
    "wrinkle": {"L": 84, "H": 30, "lattice_H": 30, "strain_max": 0.06, "strain_step": 0.004},
    "jkr": {"R": 20, "L": 46, "H": 24, "max_depth": 3.0},
}
#: committed full runs and the commands that made them
FULL = {
    "wrinkle-fem": "fem-vs-lattice run wrinkle --solver fem --json reports/data/wrinkle-fem.json",
    "wrinkle-lattice": "fem-vs-lattice run wrinkle --solver lattice --set lattice_H=30 --set strain_max=0.1 "
                       "--set strain_step=0.01 --json reports/data/wrinkle-lattice.json",
    "jkr-fem": "fem-vs-lattice run jkr --solver fem --json reports/data/jkr-fem.json",
    "jkr-fem-same-domain": "fem-vs-lattice run jkr --solver fem --set L=200 --set H=100 "
                           "--json reports/data/jkr-fem-same-domain.json",
    "jkr-lattice": "fem-vs-lattice run jkr --solver lattice --set L=200 --set H=100 "
                   "--json reports/data/jkr-lattice.json",
}


def _rel(a, b):
    return f"{(a - b) / b:+.1%}" if a is not None and b not in (None, 0) else "-"


def _fmt(v, digits=4):
    return "-" if v is None else f"{v:.{digits}g}"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _save(fig, where, name):
    fig.tight_layout()
    fig.savefig(os.path.join(where, name), dpi=120)
    plt.close(fig)


def _versions():
    rows = [(name, metadata.version(dist)) for name, dist in
            (("LAMMPS (wheel)", "lammps"), ("scikit-fem", "scikit-fem"), ("numpy", "numpy"),
             ("scipy", "scipy"))]
    rows.append(("cores", os.cpu_count()))
    rows.append(("python / machine", f"{platform.python_version()} / {platform.machine()}"))
    return _table(["software", "version"], rows)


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
            + _table(["solver", "lam", "stretch", "P_xx", "exact P_xx", "max rel. error", "wall (s)"], rows))


def _wrinkle_section(records, where, commands):
    fem, lat = records.get("fem"), records.get("lattice")
    if not (fem or lat):
        return "## Wrinkling\n\nNo wrinkle runs yet: " + "; ".join(f"`{c}`" for c in commands) + "\n"
    p = (fem or lat)["params"]
    eq_e, eq_l = wrinkle_onset_strain(p["Gs"], p["Gf"]), wrinkle_wavelength(p["h"], p["Gs"], p["Gf"])
    rows = []
    for name, rec in (("lattice", lat), ("FEM", fem)):
        if rec:
            r = rec["result"]
            depth = rec["size"].get("lattice_H", rec["params"].get("H"))
            rows.append((name, depth, f"{r['critical_strain']:.5f}", _rel(r["critical_strain"], eq_e),
                         f"{r['critical_strain_from_amplitude']:.5f}", f"{r['wavelength']:.2f}",
                         _rel(r["wavelength"], eq_l), r["n_waves"], _fmt(r["period_doubling_strain"]),
                         f"{rec['wall_time_s']:.0f}"))
    rows.append(("Eq. 3", "half space", f"{eq_e:.5f}", "", "", f"{eq_l:.2f}", "", "", "", ""))
    rows.append(("paper (lattice)", 300, PAPER["wrinkle_strain"], _rel(PAPER["wrinkle_strain"], eq_e),
                 "", PAPER["wrinkle_wavelength"], _rel(PAPER["wrinkle_wavelength"], eq_l), 8, 0.2, ""))
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, rec in (("FEM", fem), ("lattice", lat)):  # lattice on top: the curves overlap
        if rec:
            c = rec["result"]["amplitude_curve"]
            ax.plot(c["strain"], c["amplitude"], "o-" if name == "lattice" else "s-", ms=3, label=name)
    ax.axvline(eq_e, color="k", ls=":", label="Eq. 3 onset")
    ax.set_xlabel("compressive strain")
    ax.set_ylabel("wrinkle amplitude (r0)")
    ax.legend()
    _save(fig, where, "wrinkle-amplitude.png")
    return ("## Wrinkling onset and growth\n\n"
            "Onset: loss of positive definiteness of the flat compressed state (lattice: inertia of "
            "its own Hessian on the periodic cell; FEM: minimum of the neutral-stability curve). "
            "'from amplitude' extrapolates A^2 to zero. Wavelength = deformed period at onset. "
            "Commands: " + "; ".join(f"`{c}`" for c in commands) + "\n\n"
            + _table(["solver", "depth H", "onset strain", "vs Eq. 3", "onset from amplitude",
                      "wavelength", "vs Eq. 3", "waves in cell", "period doubling", "wall (s)"], rows)
            + "\n![amplitude against strain](wrinkle-amplitude.png)\n")


def _jkr_section(records, where, commands):
    if not records:
        return "## Cylindrical JKR\n\nNo JKR runs yet: " + "; ".join(f"`{c}`" for c in commands) + "\n"
    rows = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for label, rec in records.items():
        r, p = rec["result"], rec["params"]
        size = rec["size"].get("atoms") or rec["size"].get("dofs")
        unit = "atoms" if "atoms" in rec["size"] else "dofs"
        rows.append((label, f"{p['L']} x {p['H']}", p["R"], f"{r['pull_off_force']:.3f}",
                     f"{r['eq5_pull_off_force']:.3f}", _rel(r["pull_off_force"], r["eq5_pull_off_force"]),
                     f"{r['pull_off_contact_radius']:.2f}", f"{r['eq6_pull_off_contact_radius']:.2f}",
                     _fmt(r["gamma_fit"]), f"{r['gamma_predicted']:.4f}", f"{size} {unit}",
                     f"{rec['wall_time_s']:.0f}"))
        c = r["curve"]
        ax1.plot(c["depth"], c["force"], ".-", ms=2, lw=0.8, label=label)
        a, P = np.asarray(c["contact_radius"]), np.asarray(c["force"])
        ax2.plot(a[a > 0], P[a > 0], ".", ms=3, label=label)
    any_rec = next(iter(records.values()))
    p, gamma = any_rec["params"], any_rec["result"]["gamma_predicted"]
    a = np.linspace(0.01, max(max(np.asarray(r["result"]["curve"]["contact_radius"])) for r in records.values()) + 1e-9, 200)
    ax2.plot(a, jkr_force(a, p["G"], p["R"], gamma), "k-", label=f"Eq. 4, gamma = {gamma:.3f}")
    ax1.set_xlabel("indenter depth (r0)")
    ax1.set_ylabel("P (compressive > 0)")
    ax2.set_xlabel("contact half-width a (r0)")
    ax2.set_ylabel("P")
    for ax in (ax1, ax2):
        ax.legend(fontsize=8)
    _save(fig, where, "jkr-curves.png")
    return ("## Cylindrical JKR adhesion\n\n"
            "Contact half-width: gap below the gap of most tensile traction "
            "(`fem_vs_lattice/contact.py`). Pull-off: most tensile force on retraction. "
            "Eqs. 5-6 with the predicted gamma (registry-averaged lattice law). Commands: "
            + "; ".join(f"`{c}`" for c in commands) + "\n\n"
            + _table(["run", "domain L x H", "R", "pull-off force", "Eq. 5", "vs Eq. 5", "a at pull-off",
                      "Eq. 6", "gamma fit (Eq. 4)", "gamma predicted", "size", "wall (s)"], rows)
            + "\n![force-depth and force-contact curves](jkr-curves.png)\n")


def _load(name):
    path = os.path.join(REPORTS, "data", f"{name}.json")
    return read_json(path) if os.path.exists(path) else None


def build_report(quick=False) -> str:
    where = os.path.join(REPORTS, "quick") if quick else REPORTS
    os.makedirs(where, exist_ok=True)
    if quick:
        def run(scene, solver):
            rec = cached_run(scene, solver, get_scene(scene).overrides_for(solver, QUICK[scene]))
            print(f"report: {scene}/{solver} done ({rec['wall_time_s']:.0f} s)", flush=True)
            return rec
        wrinkle = {s: run("wrinkle", s) for s in ("lattice", "fem")}
        jkr = {f"{s} (same domain)": run("jkr", s) for s in ("lattice", "fem")}
        cmd = lambda scene: ("fem-vs-lattice run " + scene + " --solver SOLVER "  # noqa: E731
                             + " ".join(f"--set {k}={v}" for k, v in QUICK[scene].items()))
        wrinkle_cmds, jkr_cmds = [cmd("wrinkle")], [cmd("jkr")]
    else:
        wrinkle = {s: _load(f"wrinkle-{s}") for s in ("fem", "lattice")}
        wrinkle = {k: v for k, v in wrinkle.items() if v}
        jkr = {label: _load(name) for label, name in
               (("FEM, paper domain", "jkr-fem"), ("FEM, reduced domain", "jkr-fem-same-domain"),
                ("lattice, reduced domain", "jkr-lattice"))}
        jkr = {k: v for k, v in jkr.items() if v}
        wrinkle_cmds = [FULL["wrinkle-fem"], FULL["wrinkle-lattice"]]
        jkr_cmds = [FULL["jkr-fem"], FULL["jkr-fem-same-domain"], FULL["jkr-lattice"]]
    title = "Quick comparison report (small scenes)" if quick else "fem_vs_lattice comparison report"
    text = (f"# {title}\n\nRegenerate: `fem-vs-lattice report{' --quick' if quick else ''}`.\n\n"
            + _versions() + "\n" + _uniaxial_section() + "\n"
            + _wrinkle_section(wrinkle, where, wrinkle_cmds) + "\n"
            + _jkr_section(jkr, where, jkr_cmds) + "\n"
            + "## Solver benchmarks\n\n- FEM locking and convergence: `../fem-locking.md`\n"
              "- FEM time per Newton iteration: `../fem-timing.md`\n"
              "- LAMMPS minimisers: `../lattice-minimizers.md`\n")
    if not quick:
        text = text.replace("`../", "`")
    path = os.path.join(where, "REPORT.md")
    with open(path + ".tmp", "w") as fh:
        fh.write(text)
    os.replace(path + ".tmp", path)
    return path
