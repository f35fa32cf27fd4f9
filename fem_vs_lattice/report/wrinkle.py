"""Report section: wrinkling onset and growth (scene `wrinkle`), the FEM depth study and the sweep
beyond the paper's case."""
from __future__ import annotations

import numpy as np

from fem_vs_lattice.scenes.cases import WRINKLE_QUICK
from fem_vs_lattice.physics.references import wrinkle_onset_strain, wrinkle_wavelength
from fem_vs_lattice.report.tools import PAPER, fmt, load_record, plt, rel, run_command, run_quick, save, table

QUICK = WRINKLE_QUICK
#: committed full runs and the commands that made them
FULL = {
    "fem": "fem-vs-lattice run wrinkle --solver fem --set strain_max=0.245 --json reports/data/wrinkle-fem.json",
    "lattice": "fem-vs-lattice run wrinkle --solver lattice --set lattice_H=30 --set strain_step=0.01 "
               "--set strain_max=0.225 --set min_style=newton --json reports/data/wrinkle-lattice.json",
}
#: FEM runs on the lattice's exact cell (L = 337, H = 30), to separate depth and seed in the
#: lattice's missing period doubling: data file -> subharmonic_fraction it used
SAME_CELL = {"wrinkle-fem-H30": 0.05, "wrinkle-fem-H30-seed1": 0.02}
#: the published protocol: about 30,000 MD steps (plus a minimisation) per 0.001 of strain
PUBLISHED_EVALUATIONS_PER_MILLISTRAIN = 30000
#: snapshot strains of the figure: before and after period doubling (nearest stored profile)
SNAPSHOTS = (0.15, 0.25)


def section(quick, where):
    if quick:
        records = {s: run_quick("wrinkle", s, QUICK) for s in ("lattice", "fem")}
        commands = [run_command("wrinkle", QUICK)]
        extra = {}
    else:
        records = {s: load_record(f"wrinkle-{s}") for s in ("fem", "lattice")}
        records = {k: v for k, v in records.items() if v}
        commands = [FULL["fem"], FULL["lattice"]]
        extra = {"depth": load_record("wrinkle-depth-fem"), "sweep": load_record("wrinkle-sweep"),
                 "same_cell": {name: load_record(name) for name in SAME_CELL}}
    return _section(records, where, commands, extra)


def _section(records, where, commands, extra):
    fem, lat = records.get("fem"), records.get("lattice")
    if not (fem or lat):
        return "## Wrinkling\n\nNo wrinkle runs yet: " + "; ".join(f"`{c}`" for c in commands) + "\n"
    p = (fem or lat)["params"]
    eq_e, eq_l = wrinkle_onset_strain(p["Gs"], p["Gf"]), wrinkle_wavelength(p["h"], p["Gs"], p["Gf"])
    depth = extra.get("depth")
    rows = []
    for name, rec in (("lattice", lat), ("FEM", fem)):
        if rec:
            r = rec["result"]
            d = rec["size"].get("lattice_H", rec["params"].get("H"))
            rows.append((name, d, f"{r['critical_strain']:.5f}", rel(r["critical_strain"], eq_e),
                         f"{r['critical_strain_from_amplitude']:.5f}", f"{r['wavelength']:.2f}",
                         rel(r["wavelength"], eq_l), r["n_waves"], fmt(r["period_doubling_strain"]),
                         f"{rec['wall_time_s']:.0f}"))
    same = _depth_case(depth, p.get("lattice_H", 30)) if depth else None
    if same:
        c = same["paper_cell"]
        rows.append(("FEM, lattice's geometry (L = 337, H = 30)", 30, f"{c['critical_strain']:.5f}",
                     rel(c["critical_strain"], eq_e), "", f"{c['wavelength']:.2f}",
                     rel(c["wavelength"], eq_l), c["n_waves"], "", ""))
    same_cell = {k: v for k, v in extra.get("same_cell", {}).items() if v}
    for name, rec in same_cell.items():
        r, f = rec["result"], SAME_CELL[name]
        rows.append((f"FEM, lattice's cell, imperfection's period-2L/n part {f / 2:.1%}",
                     rec["params"]["H"], f"{r['critical_strain']:.5f}", rel(r["critical_strain"], eq_e),
                     f"{r['critical_strain_from_amplitude']:.5f}", f"{r['wavelength']:.2f}",
                     rel(r["wavelength"], eq_l), r["n_waves"], fmt(r["period_doubling_strain"]),
                     f"{rec['wall_time_s']:.0f}"))
    rows.append(("Eq. 3", "half space", f"{eq_e:.5f}", "", "", f"{eq_l:.2f}", "", "", "", ""))
    rows.append(("paper (lattice)", 300, PAPER["wrinkle_strain"], rel(PAPER["wrinkle_strain"], eq_e),
                 "", PAPER["wrinkle_wavelength"], rel(PAPER["wrinkle_wavelength"], eq_l), 8, 0.2, ""))
    _amplitude_figure(fem, lat, eq_e, where)
    text = ("## Wrinkling onset and growth\n\n"
            "Onset: loss of positive definiteness of the flat compressed state (lattice: inertia of "
            "its own Hessian on the periodic cell; FEM: minimum of the neutral-stability curve). "
            "'from amplitude' extrapolates A^2 to zero. Wavelength = deformed period at onset. "
            "Period doubling: first strain where the half-frequency Fourier component of the surface "
            "reaches 0.1 of the wrinkle's. Wall times were measured with other jobs sharing the two "
            "cores. Commands: " + "; ".join(f"`{c}`" for c in commands)
            + (f"; FEM row on the lattice's geometry: `{depth['command']}`" if same else "")
            + "".join(f"; `{rec['command']}`" for rec in same_cell.values()) + "\n\n"
            + table(["solver", "depth H", "onset strain", "vs Eq. 3", "onset from amplitude",
                     "wavelength", "vs Eq. 3", "waves in cell", "period doubling", "wall (s)"], rows))
    if lat and lat["result"]["period_doubling_strain"] is None:
        text += _doubling_text(lat, fem, same_cell)
    if same and lat:
        e_l, e_f = lat["result"]["critical_strain"], same["paper_cell"]["critical_strain"]
        text += (f"\nLattice onset against the FEM on the same geometry (L = 337, H = 30, 8 waves): "
                 f"{e_l:.5f} vs {e_f:.5f}, {rel(e_l, e_f)} (target: within 6 %).\n")
    text += _evaluations_text(lat)
    text += "\n![amplitude against strain](wrinkle-amplitude.png)\n"
    if _snapshot_figure(fem, lat, where):
        text += ("\nSurface profiles before and after period doubling (stored in the run records "
                 "as `surface_profiles`; current positions of the top nodes, height about the "
                 "mean):\n\n![surface snapshots](wrinkle-snapshots.png)\n")
    if depth:
        text += _depth_text(depth)
    if extra.get("sweep"):
        text += _sweep_text(extra["sweep"])
    return text


def _ratio_before(curve, strain):
    """(strain, half-frequency ratio) at the last path strain below `strain`."""
    e, r = np.asarray(curve["strain"]), np.asarray(curve["period_doubling_ratio"])
    k = int(np.flatnonzero(e < strain)[-1])
    return e[k], r[k]


def _doubling_text(lat, fem, same_cell):
    """Why the lattice shows no period doubling: its depth, not its seed (every number from the
    committed records)."""
    c = lat["result"]["amplitude_curve"]
    text = (f"\nThe lattice (depth {lat['params']['lattice_H']}) shows no period doubling up to "
            f"its last strain {c['strain'][-1]:.3f} (half-frequency ratio "
            f"{c['period_doubling_ratio'][-1]:.2g} there, threshold 0.1)")
    if fem and fem["result"]["period_doubling_strain"] is not None:
        text += (f", where the FEM on the paper's depth {fem['params']['H']} has doubled since "
                 f"{fem['result']['period_doubling_strain']:.3f}")
    text += "."
    runs = [(SAME_CELL[name], rec) for name, rec in same_cell.items()]
    doubled = [(f, rec) for f, rec in runs if rec["result"]["period_doubling_strain"] is not None]
    if not doubled:
        return text + "\n"
    parts = []
    for f, rec in runs:
        pd = rec["result"]["period_doubling_strain"]
        if pd is None:
            parts.append(f"with a period-2L/n part of {f / 2:.1%} it does not double up to "
                         f"{rec['result']['amplitude_curve']['strain'][-1]:.3f}")
            continue
        e0, r0 = _ratio_before(rec["result"]["amplitude_curve"], pd)
        parts.append(f"with a period-2L/n part of {f / 2:.1%} of the wrinkle it doubles at {pd:.3f} "
                     f"(ratio {r0:.2g} at {e0:.3f})")
    strains = [rec["result"]["period_doubling_strain"] for _, rec in doubled]
    e_first = min(strains)
    text += " On the lattice's own cell (L = 337, H = 30) the FEM doubles later: " + "; ".join(parts) + "."
    if len(doubled) == len(runs) > 1 and fem and fem["result"]["period_doubling_strain"] is not None:
        step = doubled[0][1]["params"]["strain_step"]
        moved = max(strains) - min(strains)
        text += (" The seed's size " + (f"does not move the doubling (on steps of {step:g})"
                                        if moved < 0.5 * step else f"moves the doubling by {moved:.3f}")
                 + f", the depth (300 to 30) moves it by {e_first - fem['result']['period_doubling_strain']:+.3f}: the "
                 "shallow cell, not the seed, holds it back (the period-doubled wave, period "
                 f"{2 * lat['result']['wavelength_reference']:.0f}, reaches the fixed bottom).")
    ref = doubled[0][1]["result"]["amplitude_curve"]
    e_l, r_l = _ratio_before(c, e_first - 0.015)  # well before the FEM's snap
    k = int(np.argmin(np.abs(np.asarray(ref["strain"]) - e_l)))
    text += (f" The lattice's equilibria stop at {c['strain'][-1]:.3f}, "
             f"{'below' if c['strain'][-1] < e_first else 'past'} the FEM's first doubling strain on "
             f"the same cell, {e_first:.3f}; its next increment, to 0.234, is the one its minimisers "
             "failed on (below): that is the snap to the doubled branch, not a missing instability. "
             "Nor does the lattice's seed decide it: the seed is a displacement of the first state "
             "past onset on a perfect lattice, and its period-2L/n part relaxes at once (ratio "
             f"{c['period_doubling_ratio'][_first_grown(lat)]:.2g} at the first wrinkled strain, "
             f"{lat['params'].get('lattice_subharmonic', 0.01):.0%} seeded); what remains is the "
             "lattice's own imperfection (337 is not a whole number of 8 waves), as large as the "
             f"FEM's persistent (geometric) one before doubling: ratio {r_l:.2g} at {e_l:.3f} against "
             f"{ref['period_doubling_ratio'][k]:.2g} at {ref['strain'][k]:.3f}.\n")
    return text


def _first_grown(rec):
    """Index of the first path strain whose amplitude exceeds ten times the seed."""
    a = np.asarray(rec["result"]["amplitude_curve"]["amplitude"])
    return int(np.flatnonzero(a > 10 * rec["params"]["seed_amplitude"])[0])


def _depth_case(depth, H):
    return next((c for c in depth["cases"] if c["H"] == H), None)


def _amplitude_figure(fem, lat, eq_e, where):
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


def _snapshot_figure(fem, lat, where):
    """Side by side (columns: solvers; rows: strains nearest SNAPSHOTS) from surface_profiles."""
    recs = [(name, rec) for name, rec in (("lattice", lat), ("FEM", fem))
            if rec and "surface_profiles" in rec["result"]]
    if not recs:
        return False
    fig, axes = plt.subplots(len(SNAPSHOTS), len(recs), figsize=(5 * len(recs), 2.2 * len(SNAPSHOTS)),
                             squeeze=False, sharey=True)
    for j, (name, rec) in enumerate(recs):
        sp = rec["result"]["surface_profiles"]
        pd = rec["result"]["period_doubling_strain"]
        for i, target in enumerate(SNAPSHOTS):
            k = int(np.argmin(np.abs(np.asarray(sp["strain"]) - target)))
            x, y = np.asarray(sp["x"][k]), np.asarray(sp["y"][k])
            x = np.mod(x, rec["params"]["L"] * (1 - sp["strain"][k]))  # periodic images into the cell
            order = np.argsort(x)
            ax = axes[i, j]
            ax.plot(x[order], y[order] - y.mean(), "-", lw=1)
            state = "" if pd is None else (" (after period doubling)" if sp["strain"][k] >= pd
                                           else " (before period doubling)")
            ax.set_title(f"{name}, strain {sp['strain'][k]:.3f}{state}", fontsize=9)
            ax.set_xlabel("x (current)")
            ax.set_ylabel("y - mean")
    save(fig, where, "wrinkle-snapshots.png")
    return True


def _evaluations_text(lat):
    if not lat:
        return ""
    s = lat["size"]
    strain_max = lat["params"]["strain_max"]
    published = int(round(strain_max / 0.001)) * PUBLISHED_EVALUATIONS_PER_MILLISTRAIN
    n = s["force_evaluations_path"]
    newton = s.get("newton")
    text = (f"\nLattice cost to strain {strain_max:g}: {n:,} LAMMPS force evaluations on the "
            f"compression path ({len(lat['result']['amplitude_curve']['strain'])} equilibria), against "
            f"at least {published:,} for the published protocol ({PUBLISHED_EVALUATIONS_PER_MILLISTRAIN:,} "
            f"MD steps per 0.001 of strain, its minimisations not counted): {published / n:,.0f}x fewer.")
    if newton:
        text += (f" Minimiser: Newton with the lattice's own Hessian (numpy, {newton['factorizations']:,} "
                 f"sparse factorisations) on LAMMPS's energy and forces, falling back to LAMMPS's CG "
                 f"{newton['fallbacks']} times in {newton['calls']} minimisations; predictor: flat state "
                 "plus the wrinkle extrapolated in sqrt(strain - onset).")
    text += f" Onset (Hessian inertia): {s['force_evaluations_onset']} Newton iterations on a flat column."
    if strain_max < 0.25:
        text += (" The lattice path stops short of 25 %: with strain_max=0.25 (the same command) "
                 "the increment to 0.234 failed and so did its halves down to 0.2266 (Newton found "
                 "no minimum, LAMMPS's CG none in 20,000 iterations, and FIRE inverted an element "
                 "of the film); the run refuses there: the snap to the "
                 "period-doubled branch is not followed yet.")
    return text + "\n"


def _rel2(a, b):
    return f"{(a - b) / b:+.2%}"


def _depth_text(depth):
    rows = []
    ref = _depth_case(depth, 300)
    for c in depth["cases"]:
        f, cell = c["free_wavelength"], c["paper_cell"]
        rf = ref["free_wavelength"]
        rows.append((c["H"], f"{f['critical_strain']:.5f}", _rel2(f["critical_strain"], rf["critical_strain"]),
                     f"{f['wavelength_reference']:.2f}", _rel2(f["wavelength_reference"], rf["wavelength_reference"]),
                     f"{f['wavelength']:.2f}", f"{cell['critical_strain']:.5f}",
                     _rel2(cell["critical_strain"], ref["paper_cell"]["critical_strain"]), cell["n_waves"]))
    text = ("\n### Does the depth change the onset? (FEM)\n\n"
            "Minimum of the FEM neutral-stability curve (any wavelength) and the critical strain of "
            "the L = 337 cell (wavelengths 337/n only; n = 7, 8, 9 checked) for the paper's bilayer "
            f"at four body heights. Command: `{depth['command']}`.\n\n"
            + table(["H", "onset strain", "vs H = 300", "wavelength (reference)", "vs H = 300",
                     "wavelength (deformed)", "L = 337 cell: onset", "vs H = 300", "waves"], rows))
    shallow = _depth_case(depth, 30)
    if shallow:
        f, rf = shallow["free_wavelength"], ref["free_wavelength"]
        text += ("\nAt the lattice's depth H = 30 the onset strain is "
                 f"{_rel2(f['critical_strain'], rf['critical_strain'])} off the H = 300 value "
                 f"(L = 337 cell: {_rel2(shallow['paper_cell']['critical_strain'], ref['paper_cell']['critical_strain'])}) "
                 f"and the free wavelength {_rel2(f['wavelength_reference'], rf['wavelength_reference'])}; "
                 "the periodic cell fixes the wavelength at 337/8 in both solvers, so the reduced "
                 "depth does not change the onset the lattice reports by more than that. The "
                 "critical mode decays as exp(-2 pi y / lambda): "
                 f"{np.exp(-2 * np.pi * 30 / rf['wavelength_reference']):.1%} of its surface value "
                 f"30 below the surface for lambda = {rf['wavelength_reference']:.1f}.\n")
    return text


def _sweep_text(sweep):
    rows = []
    for c in sweep["cases"]:
        eq, fe, la, same = c["eq3"], c["fem"], c["lattice"], c["fem_same_geometry"]
        rows.append((c["Gf_over_Gs"], c["h"], f"{eq['critical_strain']:.5f}",
                     f"{fe['critical_strain']:.5f}", rel(fe["critical_strain"], eq["critical_strain"]),
                     f"{la['critical_strain']:.5f}", rel(la["critical_strain"], fe["critical_strain"]),
                     f"{same['critical_strain']:.5f}", rel(la["best_cell_critical_strain"], same["critical_strain"]),
                     f"{eq['wavelength']:.1f}", f"{fe['wavelength']:.1f}", rel(fe["wavelength"], eq["wavelength"]),
                     f"{la['wavelength']:.1f}", f"{fe['H']:.0f} / {la['H']}"))
    return ("\n### Beyond the paper: Gf/Gs and film thickness\n\n"
            "Onset strain and deformed wavelength from Eq. 3, the FEM (minimum of the neutral-stability "
            "curve on a deep body) and the lattice (Hessian inertia on periodic cells of one "
            "wavelength, whole spacings, minimum by a parabola over the cell length), Gs = 2 and "
            "lam = 20 G in both layers. 'FEM same geometry' is the FEM critical strain of the "
            "lattice's best cell (same L and depth), compared with the lattice's own value for that "
            f"cell. Command: `{sweep['command']}`.\n\n"
            + table(["Gf/Gs", "h", "Eq. 3 onset", "FEM onset", "FEM vs Eq. 3", "lattice onset",
                     "lattice vs FEM", "FEM same geometry", "lattice vs it", "Eq. 3 wavelength",
                     "FEM wavelength", "FEM vs Eq. 3", "lattice wavelength", "depth FEM / lattice"], rows)
            + _sweep_paragraph(sweep))


def _sweep_paragraph(sweep):
    """Where Eq. 3 stops being accurate, and why: every number from the sweep's cases."""
    cases = {(c["Gf_over_Gs"], c["h"]): c for c in sweep["cases"]}
    d = lambda a, b: (a - b) / b
    fem_eq = {k: (d(c["fem"]["critical_strain"], c["eq3"]["critical_strain"]),
                  d(c["fem"]["wavelength"], c["eq3"]["wavelength"])) for k, c in cases.items()}
    lat_same = {k: d(c["lattice"]["best_cell_critical_strain"], c["fem_same_geometry"]["critical_strain"])
                for k, c in cases.items()}
    out = []
    if (100, 2) in cases:
        e, l = fem_eq[(100, 2)]
        out.append(f"At the paper's Gf/Gs = 100 the FEM onset is {e:+.2%} off Eq. 3 in strain and "
                   f"{l:+.2%} in deformed wavelength (h = 2; target 3 %).")
    off = [f"Gf/Gs = {k[0]}, h = {k[1]}: strain {e:+.1%}, wavelength {l:+.1%}"
           for k, (e, l) in sorted(fem_eq.items()) if abs(e) > 0.03 or abs(l) > 0.03]
    out.append("The FEM departs from Eq. 3 by more than 3 % at " + ("; ".join(off) if off else "no case")
               + ".")
    soft = [k for k in cases if k[0] == min(r for r, _ in cases)]
    if soft:
        k = sorted(soft)[0]
        out.append(f"Finite strain: at Gf/Gs = {k[0]} the onset strain is "
                   f"{cases[k]['fem']['critical_strain']:.3f}, no longer small; Eq. 3 is the "
                   "small-strain limit (film and substrate pre-strain, the film's thickening by "
                   "lateral expansion and the change of the stiffnesses under the pre-stress are "
                   "left out), which the FEM includes.")
    nu = 20.0 / (2 * 21.0)
    out.append(f"Compressibility: lam = 20 G is a Poisson ratio of {nu:.3f}, not 1/2. Both layers "
               "have the same ratio, so to leading order it scales the film's plane-strain modulus "
               "and the substrate's surface stiffness alike and cancels in Gs/Gf; what is left is "
               "bounded by the FEM-Eq. 3 differences at Gf/Gs = 100 and 1000 above.")
    by_h = {h: [v for (r, hh), v in lat_same.items() if hh == h] for h in (2, 4)}
    if by_h[2] and by_h[4]:
        out.append("Film resolution of the lattice: against the FEM on the same cell and depth the "
                   f"lattice onset differs by {min(by_h[2]):+.1%} to {max(by_h[2]):+.1%} with a "
                   f"2-row film (h = 2) and {min(by_h[4]):+.1%} to {max(by_h[4]):+.1%} with 4 rows "
                   "(h = 4): a film one or two elements thick bends as a coarse discretisation, "
                   "and the difference shrinks as the film gets more rows.")
    stiff = sorted(k for k in cases if k[0] == max(r for r, _ in cases))
    for k in stiff:
        c = cases[k]
        out.append(f"Depth at Gf/Gs = {k[0]}, h = {k[1]}: wavelength {c['fem']['wavelength']:.0f} "
                   f"against a lattice depth of {c['lattice']['H']}; the FEM on that shallow cell gives "
                   f"{c['fem_same_geometry']['critical_strain']:.5f} against {c['fem']['critical_strain']:.5f} "
                   f"deep ({d(c['fem_same_geometry']['critical_strain'], c['fem']['critical_strain']):+.1%}): "
                   "there a bounded substrate is stiffer than the half space of Eq. 3.")
    return "\n" + " ".join(out) + "\n"
