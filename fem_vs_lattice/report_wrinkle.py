"""Report section: wrinkling onset and growth (scene `wrinkle`)."""
from __future__ import annotations

from .references import wrinkle_onset_strain, wrinkle_wavelength
from .report_tools import PAPER, fmt, load_record, plt, rel, run_command, run_quick, save, table

#: small scene of the quick report
QUICK = {"L": 84, "H": 30, "lattice_H": 30, "strain_max": 0.06, "strain_step": 0.004}
#: committed full runs and the commands that made them
FULL = {
    "fem": "fem-vs-lattice run wrinkle --solver fem --json reports/data/wrinkle-fem.json",
    "lattice": "fem-vs-lattice run wrinkle --solver lattice --set lattice_H=30 --set strain_max=0.1 "
               "--set strain_step=0.01 --json reports/data/wrinkle-lattice.json",
}


def section(quick, where):
    if quick:
        records = {s: run_quick("wrinkle", s, QUICK) for s in ("lattice", "fem")}
        commands = [run_command("wrinkle", QUICK)]
    else:
        records = {s: load_record(f"wrinkle-{s}") for s in ("fem", "lattice")}
        records = {k: v for k, v in records.items() if v}
        commands = [FULL["fem"], FULL["lattice"]]
    return _section(records, where, commands)


def _section(records, where, commands):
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
            rows.append((name, depth, f"{r['critical_strain']:.5f}", rel(r["critical_strain"], eq_e),
                         f"{r['critical_strain_from_amplitude']:.5f}", f"{r['wavelength']:.2f}",
                         rel(r["wavelength"], eq_l), r["n_waves"], fmt(r["period_doubling_strain"]),
                         f"{rec['wall_time_s']:.0f}"))
    rows.append(("Eq. 3", "half space", f"{eq_e:.5f}", "", "", f"{eq_l:.2f}", "", "", "", ""))
    rows.append(("paper (lattice)", 300, PAPER["wrinkle_strain"], rel(PAPER["wrinkle_strain"], eq_e),
                 "", PAPER["wrinkle_wavelength"], rel(PAPER["wrinkle_wavelength"], eq_l), 8, 0.2, ""))
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, rec in (("FEM", fem), ("lattice", lat)):  # lattice on top: the curves overlap
        if rec:
            c = rec["result"]["amplitude_curve"]
            ax.plot(c["strain"], c["amplitude"], "o-" if name == "lattice" else "s-", ms=3, label=name)
    ax.axvline(eq_e, color="k", ls=":", label="Eq. 3 onset")
    ax.set_xlabel("compressive strain")
    ax.set_ylabel("wrinkle amplitude (r0)")
    ax.legend()
    save(fig, where, "wrinkle-amplitude.png")
    return ("## Wrinkling onset and growth\n\n"
            "Onset: loss of positive definiteness of the flat compressed state (lattice: inertia of "
            "its own Hessian on the periodic cell; FEM: minimum of the neutral-stability curve). "
            "'from amplitude' extrapolates A^2 to zero. Wavelength = deformed period at onset. "
            "Commands: " + "; ".join(f"`{c}`" for c in commands) + "\n\n"
            + table(["solver", "depth H", "onset strain", "vs Eq. 3", "onset from amplitude",
                      "wavelength", "vs Eq. 3", "waves in cell", "period doubling", "wall (s)"], rows)
            + "\n![amplitude against strain](wrinkle-amplitude.png)\n")
