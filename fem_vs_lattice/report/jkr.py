"""Report section: cylindrical JKR adhesion (scene `jkr`)."""
from __future__ import annotations

import os

import numpy as np

from fem_vs_lattice.scenes.cases import JKR_QUICK
from fem_vs_lattice.physics.references import (jkr_force, jkr_pull_off_contact_radius, jkr_pull_off_force,
                         plane_strain_modulus, tabor_parameter)
from fem_vs_lattice.report.tools import (PAPER, REPORTS, fmt, load_record, plt, rel, run_command, run_quick, save,
                           table)
from fem_vs_lattice.results import read_json, write_figure
from fem_vs_lattice.paths.measures import pull_off_index
from fem_vs_lattice.scenes.jkr import branch_gamma_fits, depth_weighted_gamma_fit

QUICK = JKR_QUICK


def _full(label, name, solver, **sets):
    return (label, name, run_command("jkr", sets, solver, data_file=name))


#: committed full runs (label, data file, command)
FULL = (
    _full("FEM, paper domain", "jkr-fem", "fem"),
    _full("FEM, reduced domain", "jkr-fem-same-domain", "fem", L=200, H=100),
    _full("lattice, reduced domain", "jkr-lattice", "lattice", L=200, H=100),
    _full("FEM, paper domain", "jkr-fem-R90", "fem", R=90),
    _full("FEM, reduced domain", "jkr-fem-R90-200x100", "fem", R=90, L=200, H=100, max_depth=3.5),
    _full("lattice, reduced domain", "jkr-lattice-R90-200x100", "lattice", R=90, L=200, H=100,
          max_depth=3.5),
    _full("FEM, paper domain", "jkr-fem-R400", "fem", R=400),
    _full("FEM, reduced domain", "jkr-fem-R400-200x100", "fem", R=400, L=200, H=100, max_depth=3.5),
    _full("lattice, reduced domain", "jkr-lattice-R400-200x100", "lattice", R=400, L=200,
          H=100, max_depth=3.5),
    _full("FEM, paper domain, lam = 1000 G", "jkr-fem-R200-lam2000", "fem", lam=2000),
)
#: wanted, not run yet (the section says so, with the command)
MISSING = ()
#: the R = 200 runs drawn as curves (paper Fig. 3c-d)
CURVES = ("jkr-fem", "jkr-fem-same-domain", "jkr-lattice")
DISCRETENESS = "python -m fem_vs_lattice.studies.benchmarks.jkr_discreteness"
SNAPSHOTS = "python -m fem_vs_lattice.studies.benchmarks.jkr_snapshots"


def section(quick, where):
    if quick:
        records = {f"{s} (same domain)": run_quick("jkr", s, QUICK) for s in ("lattice", "fem")}
        return _section(records, where, [run_command("jkr", QUICK)])
    loaded = [(label, name, cmd, load_record(name)) for label, name, cmd in FULL]
    loaded = [item for item in loaded if item[3]]
    curves = {f"{label}, R = {rec['params']['R']:g}": rec for label, name, _, rec in loaded
              if name in CURVES}
    text = _section(curves, where, [cmd for _, name, cmd, _ in loaded if name in CURVES])
    if loaded:
        text += _sweep(loaded, where) + _effects(loaded) + _pinning(loaded, where)
    return text + _discreteness() + _surface_stiffness() + _snapshots(where)


def _size(rec):
    unit = "atoms" if "atoms" in rec["size"] else "dofs"
    return f"{rec['size'][unit]} {unit}"


def _section(records, where, commands):
    if not records:
        return "## Cylindrical JKR\n\nNo JKR runs yet: " + "; ".join(f"`{c}`" for c in commands) + "\n"
    rows = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for label, rec in records.items():
        r, p = rec["result"], rec["params"]
        rows.append((label, f"{p['L']} x {p['H']}", p["R"], f"{r['pull_off_force']:.3f}",
                     f"{r['eq5_pull_off_force']:.3f}", rel(r["pull_off_force"], r["eq5_pull_off_force"]),
                     f"{r['pull_off_contact_radius']:.2f}", f"{r['eq6_pull_off_contact_radius']:.2f}",
                     fmt(depth_weighted_gamma_fit(r, p["G"], p["R"])), f"{r['gamma_predicted']:.4f}", _size(rec),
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
            "(`fem_vs_lattice/physics/contact.py`). Pull-off: most tensile force on retraction. "
            "Eqs. 5-6 with the predicted gamma (registry-averaged lattice law). Commands: "
            + "; ".join(f"`{c}`" for c in commands) + "\n\n"
            + table(["run", "domain L x H", "R", "pull-off force", "Eq. 5", "vs Eq. 5", "a at pull-off",
                      "Eq. 6", "gamma fit (Eq. 4, depth-weighted)", "gamma predicted", "size", "wall (s)"], rows)
            + "\n![force-depth and force-contact curves](jkr-curves.png)\n")


def _default_material(rec):
    return rec["params"]["lam"] == 40.0


def _sweep(loaded, where):
    """Paper Fig. 3e: pull-off force and contact half-width against R, both solvers, Eqs. 5-6."""
    rows = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    markers = {"FEM, paper domain": "o", "FEM, reduced domain": "s", "lattice, reduced domain": "^"}
    series = {}
    for label, name, cmd, rec in loaded:
        if not _default_material(rec):
            continue
        r, p = rec["result"], rec["params"]
        fits = branch_gamma_fits(r, p["G"], p["R"])
        rows.append((f"{p['R']:g}", label, f"{p['L']} x {p['H']}", f"{r['pull_off_force']:.2f}",
                     rel(r["pull_off_force"], r["eq5_pull_off_force"]),
                     f"{r['pull_off_contact_radius']:.2f}",
                     rel(r["pull_off_contact_radius"], r["eq6_pull_off_contact_radius"]),
                     fmt(depth_weighted_gamma_fit(r, p["G"], p["R"])), fmt(r["gamma_fit"]),
                     fmt(fits["approach"]), fmt(fits["retraction"]), _size(rec),
                     f"{rec['wall_time_s']:.0f}", f"`{name}`"))
        series.setdefault(label, []).append((p["R"], r["pull_off_force"], r["pull_off_contact_radius"],
                                            f"{p['L']}x{p['H']}"))
    gamma = loaded[0][3]["result"]["gamma_predicted"]
    G = loaded[0][3]["params"]["G"]
    R = np.linspace(60, 450, 100)
    for g, style, what in ((gamma, "k-", f"gamma predicted = {gamma:.3f}"),
                           (PAPER["gamma_fit"], "k--", f"paper's fit gamma = {PAPER['gamma_fit']}")):
        ax1.plot(R, jkr_pull_off_force(G, R, g), style, lw=0.8, label=f"Eq. 5, {what}")
        ax2.plot(R, jkr_pull_off_contact_radius(G, R, g), style, lw=0.8, label=f"Eq. 6, {what}")
    for label, pts in series.items():
        pts.sort()
        Rs, P, a, _ = zip(*pts)
        ax1.plot(Rs, P, markers.get(label, "x"), label=label)
        ax2.plot(Rs, a, markers.get(label, "x"), label=label)
    ax1.set_ylabel("pull-off force |P_cr|")
    ax2.set_ylabel("contact half-width at pull-off a_cr")
    for ax in (ax1, ax2):
        ax.set_xlabel("indenter radius R")
        ax.legend(fontsize=7)
    save(fig, where, "jkr-radius.png")
    commands = "; ".join(f"`{cmd}`" for _, _, cmd, rec in loaded if _default_material(rec))
    shallow = "".join(f"; the R = {rec['params']['R']:g} lattice run to {rec['params']['max_depth']:g} "
                      f"took {rec['wall_time_s'] / 60:.0f} min" for _, _, _, rec in loaded
                      if rec["solver"] == "lattice" and rec["params"]["max_depth"] < 9)
    missing = [cmd for _, name, cmd in MISSING if not load_record(name)]
    missing = ("Not run (it would not have finished in the time left): "
               + "; ".join(f"`{c}`" for c in missing) + ". ") if missing else ""
    return ("\n### Pull-off against the indenter radius (paper Fig. 3e)\n\n"
            "Reduced domain: 200 x 100 for every R. For R = 90 and 400 both solvers on it indent to "
            "max_depth = 3.5 instead of 9 (pull-in is near 2.2-2.4 and the contact is then already "
            "wider than at pull-off; on the lattice the deepest point's effect is measured in the "
            "effects table, row `lattice-max-depth-9`): the lattice's cost is in the contact steps (the contact edge "
            "snaps site by site, each snap found by cutting the step to its minimum), and the "
            "first R = 90 lattice run (to depth 9) had only reached depth 4.57 (pull-in at 2.39) "
            "after 27 min on this loaded machine and was stopped" + shallow + ". " + missing + "`gamma fit`: Eq. 4 fitted to all contact points, each "
            "weighted by its share of the depth travel (`scenes.jkr.depth_weighted_gamma_fit`: the fit of "
            "equal depth increments, as the paper's indenter moves 0.05 per relaxation, which does not "
            "follow where the adaptive path put its points; the headline gamma of this report); "
            "`per point`: the same fit with every point alike, which does follow them (between two cores "
            "that locate the same lattice snaps with different steps: the paths benchmark's "
            "`lattice-jkr-*` cases); `approach` / "
            "`retraction`: fitted to each branch alone (`scenes.jkr.branch_gamma_fits`; equal for "
            "a reversible interface). Commands: " + commands + "\n\n"
            + table(["R", "run", "domain", "pull-off force", "vs Eq. 5", "a at pull-off", "vs Eq. 6",
                     "gamma fit", "per point", "approach", "retraction", "size", "wall (s)", "data"],
                    rows)
            + "\n![pull-off force and radius against R](jkr-radius.png)\n")


def _by(loaded, R, label, lam=40.0):
    for lab, _, _, rec in loaded:
        if lab.startswith(label) and rec["params"]["R"] == R and rec["params"]["lam"] == lam:
            return rec
    return None


def _ratio(a, b, key):
    return rel(a["result"][key], b["result"][key]) if a and b else "-"


def _effects(loaded):
    """Each effect behind the residual differences, measured (or bounded) by its own comparison."""
    rows = []
    base = _by(loaded, 200.0, "FEM, paper domain")
    stiff = next((rec for lab, _, _, rec in loaded if not _default_material(rec)), None)
    if base and stiff:
        G, lam, lam2 = base["params"]["G"], base["params"]["lam"], stiff["params"]["lam"]
        linear = (plane_strain_modulus(G, lam) / plane_strain_modulus(G, lam2)) ** (1 / 3) - 1
        rows.append(("(a) compressibility", "200", f"FEM lam = {lam:g} vs lam = {lam2:g}, paper domain",
                     _ratio(base, stiff, "pull_off_force"), _ratio(base, stiff, "pull_off_contact_radius"),
                     f"linear theory (E*(lam)/E*({lam2:g}))^(1/3) - 1 = {linear:+.1%} on the force"))
        r = stiff["result"]
        mu = tabor_parameter(200.0, r["gamma_predicted"], plane_strain_modulus(G, lam2),
                             _equilibrium_gap(stiff))
        rows.append(("(b) finite range alone", "200",
                     f"FEM lam = {lam2:g}, paper domain, vs Eqs. 5-6; Tabor mu = {mu:.2f}",
                     rel(r["pull_off_force"], r["eq5_pull_off_force"]),
                     rel(r["pull_off_contact_radius"], r["eq6_pull_off_contact_radius"]),
                     "nearly incompressible, so only the law's finite range (and the finite paper "
                     "domain) separates it from Eqs. 5-6"))
    law_gamma = loaded[0][3]["result"]["gamma_predicted"]
    z0 = _equilibrium_gap(loaded[0][3])
    for R in sorted({rec["params"]["R"] for _, _, _, rec in loaded}):
        paper, reduced = _by(loaded, R, "FEM, paper domain"), _by(loaded, R, "FEM, reduced domain")
        lattice = _by(loaded, R, "lattice, reduced domain")
        G, lam = (paper or reduced or lattice)["params"]["G"], 40.0
        mu = tabor_parameter(R, law_gamma, plane_strain_modulus(G, lam), z0)
        if paper:
            r = paper["result"]
            rows.append(("(b) finite range (with compressibility)", f"{R:g}",
                         f"FEM paper domain vs Eqs. 5-6; Tabor mu = {mu:.2f}",
                         rel(r["pull_off_force"], r["eq5_pull_off_force"]),
                         rel(r["pull_off_contact_radius"], r["eq6_pull_off_contact_radius"]),
                         "mu = (R gamma^2 / (E*^2 z0^3))^(1/3), E* plane strain, z0 = "
                         f"{z0:.3f} (equilibrium gap)"))
        if paper and reduced:
            depths = {rec["params"]["max_depth"] for rec in (paper, reduced)}
            note = ("" if len(depths) == 1 else
                    f"max_depth {reduced['params']['max_depth']:g} vs {paper['params']['max_depth']:g}: "
                    "the FEM's contact path is reversible (equal approach and retraction gamma "
                    "fits above), so the deepest point does not change its pull-off")
            rows.append(("(c) reduced domain", f"{R:g}",
                         f"FEM {reduced['params']['L']} x {reduced['params']['H']} vs 1000 x 800",
                         _ratio(reduced, paper, "pull_off_force"),
                         _ratio(reduced, paper, "pull_off_contact_radius"), note))
        if lattice and reduced:
            fl = branch_gamma_fits(lattice["result"], G, R)
            ff = branch_gamma_fits(reduced["result"], G, R)
            rows.append(("(d) lattice discreteness", f"{R:g}",
                         f"lattice vs FEM, both {lattice['params']['L']} x {lattice['params']['H']}",
                         _ratio(lattice, reduced, "pull_off_force"),
                         _ratio(lattice, reduced, "pull_off_contact_radius"),
                         f"gamma fit approach / retraction: lattice {fmt(fl['approach'])} / "
                         f"{fmt(fl['retraction'])}, FEM {fmt(ff['approach'])} / {fmt(ff['retraction'])}"))
    rows += _discreteness_effects(loaded)
    return ("\n### What the residual differences are made of\n\n"
            "Each row isolates one effect by comparing two runs that differ in it only "
            "(runs and commands in the tables above and below). Finite range: the FEM on the paper's domain "
            "has the real, finite-range law but is compressible (lam = 20 G), so its departure "
            "from Eqs. 5-6 (incompressible, zero range) is finite range plus row (a); the Tabor "
            "parameter (`references.tabor_parameter`) is about 1-2 here, far from the JKR limit "
            "(mu > ~5), i.e. the interaction range is comparable to the elastic neck at the "
            "contact edge; yet the FEM's pull-off force on the paper's domain stays within about 1 % of "
            "Eq. 5 at every R (the "
            "contact half-width, taken at the flat force minimum, is much less well defined). "
            "Lattice discreteness (rows (d)): the registry, the minimiser tolerance and the step "
            "size are measured on the small case; the contact-edge pinning rows rebuild the "
            "lattice's excess over the FEM from its retraction branch alone (see the pinning "
            "section below). a at pull-off: the half-width at the most tensile state.\n\n"
            + table(["effect", "R", "comparison", "pull-off force", "a at pull-off", "note"], rows))


def sawtooth(result, teeth=5):
    """The lattice's retraction around the most tensile state: the contact edge stays pinned on a
    lattice site while the tension grows, then snaps inward by one site (a "trapping" jump).
    Returns the mean force rise at the ``teeth`` snaps nearest the most tensile state, the mean
    contact half-width change at them, and the number of snaps on retraction; None if there
    are fewer than ``teeth``."""
    c = result["curve"]
    snaps = [j for j in result["jumps"] if j["phase"] == "retraction" and j.get("kind") == "trapping"]
    if len(snaps) < teeth:
        return None
    i = pull_off_index(c["force"], c["phase"])
    near = sorted(snaps, key=lambda j: abs(j["index"] - i))[:teeth]
    a = c["contact_radius"]
    return {"force_rise": float(np.mean([j["force_after"] - j["force_before"] for j in near])),
            "a_step": float(np.mean([a[j["index"] - 1] - a[j["index"]] for j in near])),
            "snaps": len(snaps)}


def branch_offsets(lattice, fem, margin=0.05):
    """Mean lattice - FEM difference of P and of a at the same depth, in contact, per branch
    (FEM interpolated linearly in depth; depths within ``margin`` of the FEM branch's ends left
    out). Returns {phase: (mean dP, mean da, points)}."""
    def branch(c, phase):
        on = [i for i, ph in enumerate(c["phase"]) if ph == phase and c["contact_radius"][i] > 0]
        d = np.asarray(c["depth"])[on]
        order = np.argsort(d)
        return d[order], np.asarray(c["force"])[on][order], np.asarray(c["contact_radius"])[on][order]

    out = {}
    for phase in ("approach", "retraction"):
        dl, Pl, al = branch(lattice["curve"], phase)
        df, Pf, af = branch(fem["curve"], phase)
        if len(df) < 2:
            continue
        m = (dl > df.min() + margin) & (dl < df.max() - margin)
        if m.any():
            out[phase] = (float(np.mean(Pl[m] - np.interp(dl[m], df, Pf))),
                          float(np.mean(al[m] - np.interp(dl[m], df, af))), int(m.sum()))
    return out


def _pinning(loaded, where):
    rows = []
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for R in sorted({rec["params"]["R"] for _, _, _, rec in loaded}):
        lattice, fem = _by(loaded, R, "lattice, reduced domain"), _by(loaded, R, "FEM, reduced domain")
        if not lattice or not fem or sawtooth(lattice["result"]) is None:
            continue
        t = sawtooth(lattice["result"])
        P, Pf = lattice["result"]["pull_off_force"], fem["result"]["pull_off_force"]
        off = branch_offsets(lattice["result"], fem["result"])
        shift = lambda phase, k: f"{off[phase][k]:+.2f}" if phase in off else "-"
        rows.append((f"{R:g}", f"{P:.2f}", f"{t['force_rise']:.2f}", f"{P - t['force_rise']:.2f}",
                     f"{Pf:.2f}", rel(P - t["force_rise"], Pf), f"{t['a_step']:.2f}", t["snaps"],
                     f"{shift('approach', 0)} / {shift('retraction', 0)}",
                     f"{shift('approach', 1)} / {shift('retraction', 1)}",
                     f"{Pf - off['retraction'][0] + t['force_rise'] / 2:.2f}" if "retraction" in off else "-"))
        if R == 200.0:
            for rec, label in ((lattice, "lattice"), (fem, "FEM")):
                c = rec["result"]["curve"]
                for phase, style in (("approach", "--"), ("retraction", "-")):
                    on = [i for i, ph in enumerate(c["phase"]) if ph == phase and c["contact_radius"][i] > 0]
                    d = np.asarray(c["depth"])[on]
                    for ax, key in ((ax1, "force"), (ax2, "contact_radius")):
                        ax.plot(d, np.asarray(c[key])[on], style, lw=0.7,
                                color="C0" if label == "lattice" else "C1", label=f"{label}, {phase}")
    if not rows:
        plt.close(fig)
        return ""
    for ax, what in ((ax1, "P"), (ax2, "contact half-width a")):
        ax.set_xlabel("indenter depth (R = 200, 200 x 100)")
        ax.set_ylabel(what)
        ax.legend(fontsize=8)
    save(fig, where, "jkr-pinning.png")
    return ("\n### Contact-edge pinning on the lattice (retraction)\n\n"
            "Near pull-off the lattice's contact edge stays on a lattice site while the tension "
            "grows and then snaps inward by one site (`trapping` jumps, `report.jkr.sawtooth`); "
            "the pull-off force is the top of the highest tooth. `tooth height`: mean force rise at "
            "the 5 snaps nearest the most tensile state; `tooth bottom`: pull-off force minus it; FEM on the same "
            "domain for comparison. `P lattice - FEM`, `a lattice - FEM`: mean difference at the "
            "same depth over each branch in contact (`report.jkr.branch_offsets`; P < 0 is "
            "tension). On approach the lattice follows the FEM; on retraction the pinned edge "
            "keeps a wider contact and more tension at every depth; the last column rebuilds the "
            "lattice's pull-off from the FEM's, that offset and half a tooth.\n\n"
            + table(["R", "lattice pull-off", "tooth height", "tooth bottom", "FEM pull-off",
                     "tooth bottom vs FEM", "a step per snap", "snaps on retraction",
                     "P lattice - FEM, approach / retraction", "a lattice - FEM, approach / retraction",
                     "FEM pull-off + retraction offset + half a tooth"],
                    rows)
            + "\n![approach and retraction in contact, R = 200](jkr-pinning.png)\n")


def _discreteness_effects(loaded):
    """Rows (d1...) of the effects table: the causes of (d), each from its own measurement."""
    rows = []
    path = os.path.join(REPORTS, "data", "jkr-discreteness.json")
    cases = read_json(path)["cases"] if os.path.exists(path) else {}
    small = "R = 50, 100 x 50"
    for name, ref, what in (("fem-registry-0", "fem", "FEM with the in-register law (the lattice's "
                                                       "registry) vs the registry-averaged law"),
                            ("fem-registry-0.5", "fem", "FEM with the law above the hollows vs averaged"),
                            ("lattice-registry-0.5", "lattice", "lattice, indenter shifted by half a "
                                                                "spacing vs the published registry"),
                            ("lattice-ftol-1e-6", "lattice", "lattice, minimiser tolerance 1e-6 vs 1e-5"),
                            ("lattice-fine-steps", "lattice", "lattice, depth-step tolerances / 4"),
                            ("lattice-max-depth-9", "lattice", "lattice indented to depth 9 vs 4"),
                            ("lattice", "fem-registry-0", "lattice vs the FEM with the same (in-register) law"),
                            ("lattice-registry-0.5", "fem-registry-0.5", "lattice shifted by half a "
                             "spacing vs the FEM with the same (above-the-hollows) law")):
        if name in cases and ref in cases:
            c, r = cases[name], cases[ref]
            rows.append((f"(d) {name} / {ref}", small, what, rel(c["pull_off_force"], r["pull_off_force"]),
                         rel(c["pull_off_contact_radius"], r["pull_off_contact_radius"]), ""))
    for R in sorted({rec["params"]["R"] for _, _, _, rec in loaded}):
        lattice, fem = _by(loaded, R, "lattice, reduced domain"), _by(loaded, R, "FEM, reduced domain")
        if lattice and fem and sawtooth(lattice["result"]) and "retraction" in branch_offsets(lattice["result"], fem["result"]):
            t = sawtooth(lattice["result"])
            off = branch_offsets(lattice["result"], fem["result"])
            Pf = fem["result"]["pull_off_force"]
            rows.append(("(d) contact-edge pinning", f"{R:g}", "lattice retraction branch vs FEM "
                         "(mean offset at the same depth) + half a tooth, over the FEM pull-off",
                         f"{(-off['retraction'][0] + t['force_rise'] / 2) / Pf:+.1%}", "-",
                         f"same offset on the approach branch: {-off['approach'][0] / Pf:+.1%} (more tension > 0)"
                         if "approach" in off else ""))
    path = os.path.join(REPORTS, "data", "jkr-surface-stiffness.json")
    if os.path.exists(path):
        by = {r["wavelength"]: r["ratio"] for r in read_json(path)["rows"]}
        if 4 in by and 16 in by:
            rows.append(("(d) surface compliance", "-", "lattice surface row vs continuum, normal "
                         "load of wavelength 4 / 16", f"softer by {by[4] - 1:.0%} / {by[16] - 1:.1%}",
                         "-", "not a pull-off number; the lattice is softer, not stiffer, at "
                         "wavelengths of a few spacings"))
    return rows


def _equilibrium_gap(rec):
    from fem_vs_lattice.physics.adhesion import lattice_adhesion_law

    p = rec["params"]
    return lattice_adhesion_law(p["eps"], p["sigma"], p["rc"]).equilibrium_gap


def _discreteness():
    path = os.path.join(REPORTS, "data", "jkr-discreteness.json")
    if not os.path.exists(path):
        return ""
    data = read_json(path)
    cases = data["cases"]
    ref_l, ref_f = cases.get("lattice"), cases.get("fem")
    rows = []
    for name, c in cases.items():
        G, R = c["params"]["G"], c["params"]["R"]
        b = branch_gamma_fits(c, G, R)
        size = c["size"].get("atoms") or c["size"].get("dofs")
        rows.append((name, f"{c['pull_off_force']:.3f}",
                     rel(c["pull_off_force"], ref_l["pull_off_force"]) if ref_l else "-",
                     rel(c["pull_off_force"], ref_f["pull_off_force"]) if ref_f else "-",
                     f"{c['pull_off_contact_radius']:.2f}", fmt(depth_weighted_gamma_fit(c, G, R)), fmt(b["approach"]),
                     fmt(b["retraction"]), c["size"].get("force_evaluations", "-"), size,
                     f"{c['wall_time_s']:.0f}"))
    p = data["case_parameters"]
    return (f"\n### Lattice discreteness, measured on a small case (R = {p['R']:g}, {p['L']} x {p['H']})\n\n"
            f"One setting changed at a time (cases described in "
            f"`fem_vs_lattice/studies/benchmarks/jkr_discreteness.py`). Command: `{DISCRETENESS}` "
            f"(data `reports/data/jkr-discreteness.json`).\n\n"
            + table(["case", "pull-off force", "vs lattice", "vs FEM", "a at pull-off",
                     "gamma fit (depth-weighted)", "approach", "retraction", "force evaluations", "size", "wall (s)"], rows))


def _surface_stiffness():
    path = os.path.join(REPORTS, "data", "jkr-surface-stiffness.json")
    if not os.path.exists(path):
        return ""
    data = read_json(path)
    rows = [(r["wavelength"], f"{r['width']} x {r['depth']}", f"{r['ratio']:.4f}",
             f"{(r['ratio'] - 1) * r['wavelength'] ** 2:.2f}") for r in data["rows"]]
    return ("\n### Surface compliance of the lattice at short wavelengths\n\n"
            "Surface row loaded by a normal pressure p cos(2 pi X / lambda) (periodic block, "
            "bottom fixed, linear response): the lattice's surface displacement amplitude over "
            "the continuum half space's 2 p / (E* k) (`fem_vs_lattice/studies/benchmarks/"
            "jkr_surface_stiffness.py`). Above 1 the lattice is softer. Command: "
            f"`{data['command']}`.\n\n"
            + table(["lambda", "block", "lattice / continuum", "(ratio - 1) lambda^2"], rows))


def _snapshots(where):
    path = os.path.join(REPORTS, "data", "jkr-snapshots.json")
    if not os.path.exists(path):
        return ""
    data = read_json(path)
    states = data["states"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True, sharey=True)
    for i, state in enumerate(("pull-in", "pull-off")):
        values = np.concatenate([states[f"{s}/{state}"]["sigma_yy"] for s in ("lattice", "fem")])
        lim = float(np.percentile(np.abs(values), 99))
        for j, solver in enumerate(("lattice", "fem")):
            e, ax = states[f"{solver}/{state}"], axes[i, j]
            sc = ax.scatter(e["x"], e["y"], c=e["sigma_yy"], s=6 if solver == "lattice" else 8,
                            cmap="RdBu_r", vmin=-lim, vmax=lim)
            p = data[f"{solver}_params"]
            x = np.linspace(min(e["x"]), max(e["x"]), 200)
            ax.plot(x, p["initial_gap"] + p["R"] - e["depth"] - np.sqrt(p["R"] ** 2 - x * x), "k-",
                    lw=0.6)
            if "indenter_x" in e:
                ax.plot(e["indenter_x"], e["indenter_y"], "k.", ms=2)
            ax.set_title(f"{solver}, {state} (depth {e['depth']:.2f})", fontsize=9)
            ax.set_aspect("equal")
        fig.colorbar(sc, ax=axes[i, :].tolist(), label="sigma_yy")
    for ax in axes[-1]:
        ax.set_xlabel("x - axis")
    for ax in axes[:, 0]:
        ax.set_ylabel("y - H")
    write_figure(fig, os.path.join(where, "jkr-snapshots.png"))
    plt.close(fig)
    p = data["lattice_params"]
    return (f"\n### sigma_yy at pull-in and pull-off (paper Fig. 3b analog; R = {p['R']:g}, "
            f"{p['L']} x {p['H']})\n\n"
            "Pull-in: first state after the pull-in jump; pull-off: most tensile state on "
            "retraction. Lattice: LAMMPS `compute stress/atom` over the atom's reference area (the "
            "Cauchy stress times J; J up to 1.065 in this window by the FEM); "
            "FEM: element-averaged Cauchy sigma_yy at the deformed centroids (half model "
            "mirrored). Tension positive, stress in the units of G. Inputs (LAMMPS dump, VTU in "
            f"artefacts/jkr-snapshots/): `{data['inputs']}`; this data: `{SNAPSHOTS}` "
            "(`reports/data/jkr-snapshots.json`).\n\n![sigma_yy snapshots](jkr-snapshots.png)\n")
