"""Report section: cylindrical JKR adhesion (scene `jkr`)."""
from __future__ import annotations

import numpy as np

from .references import jkr_force
from .report_tools import fmt, load_record, plt, rel, run_command, run_quick, save, table

#: small scene of the quick report
QUICK = {"R": 20, "L": 46, "H": 24, "max_depth": 3.0}
#: committed full runs (label, data file, command)
FULL = (
    ("FEM, paper domain", "jkr-fem", "fem-vs-lattice run jkr --solver fem --json reports/data/jkr-fem.json"),
    ("FEM, reduced domain", "jkr-fem-same-domain",
     "fem-vs-lattice run jkr --solver fem --set L=200 --set H=100 --json reports/data/jkr-fem-same-domain.json"),
    ("lattice, reduced domain", "jkr-lattice",
     "fem-vs-lattice run jkr --solver lattice --set L=200 --set H=100 --json reports/data/jkr-lattice.json"),
)


def section(quick, where):
    if quick:
        records = {f"{s} (same domain)": run_quick("jkr", s, QUICK) for s in ("lattice", "fem")}
        commands = [run_command("jkr", QUICK)]
    else:
        records = {label: load_record(name) for label, name, _ in FULL}
        records = {k: v for k, v in records.items() if v}
        commands = [c for _, _, c in FULL]
    return _section(records, where, commands)


def _section(records, where, commands):
    if not records:
        return "## Cylindrical JKR\n\nNo JKR runs yet: " + "; ".join(f"`{c}`" for c in commands) + "\n"
    rows = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for label, rec in records.items():
        r, p = rec["result"], rec["params"]
        size = rec["size"].get("atoms") or rec["size"].get("dofs")
        unit = "atoms" if "atoms" in rec["size"] else "dofs"
        rows.append((label, f"{p['L']} x {p['H']}", p["R"], f"{r['pull_off_force']:.3f}",
                     f"{r['eq5_pull_off_force']:.3f}", rel(r["pull_off_force"], r["eq5_pull_off_force"]),
                     f"{r['pull_off_contact_radius']:.2f}", f"{r['eq6_pull_off_contact_radius']:.2f}",
                     fmt(r["gamma_fit"]), f"{r['gamma_predicted']:.4f}", f"{size} {unit}",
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
    save(fig, where, "jkr-curves.png")
    return ("## Cylindrical JKR adhesion\n\n"
            "Contact half-width: gap below the gap of most tensile traction "
            "(`fem_vs_lattice/contact.py`). Pull-off: most tensile force on retraction. "
            "Eqs. 5-6 with the predicted gamma (registry-averaged lattice law). Commands: "
            + "; ".join(f"`{c}`" for c in commands) + "\n\n"
            + table(["run", "domain L x H", "R", "pull-off force", "Eq. 5", "vs Eq. 5", "a at pull-off",
                      "Eq. 6", "gamma fit (Eq. 4)", "gamma predicted", "size", "wall (s)"], rows)
            + "\n![force-depth and force-contact curves](jkr-curves.png)\n")
