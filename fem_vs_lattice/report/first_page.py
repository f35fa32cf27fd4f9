"""The report's first page: per scene one short table, lattice against FEM against the closed form
and the paper, each row with its verdict against the project's target; one headline figure per
scene; the paper's claims as a checklist. Everything else is on the detail pages it links.

Verdicts compare the lattice with the FEM on the same domain (the project's question: can the
lattice be trusted where the continuum holds?) against `TARGETS`; a row that misses its target,
or a claim this project's numbers do not bear out, gets the one-line reason its detail page
measures.
"""
from __future__ import annotations

from fem_vs_lattice.physics.references import jkr_pull_off_force, wrinkle_onset_strain, wrinkle_wavelength
from fem_vs_lattice.report.jkr import QUICK as JKR_QUICK
from fem_vs_lattice.report.jkr import branch_offsets
from fem_vs_lattice.report.pulloff import QUICK as PULLOFF_QUICK
from fem_vs_lattice.report.pulloff import (CASE_KEYS, case_key, doubling_reading, preload_turns, sec51_reading,
                                           turns_apart, wave_count)
from fem_vs_lattice.report.summary import (committed_records, paper_crossover_reading, paper_pulloff_reading,
                                           protocol_of)
from fem_vs_lattice.report.tools import PAPER, fmt, load_record, run_quick, side_of_one, table
from fem_vs_lattice.report.wrinkle import QUICK as WRINKLE_QUICK
from fem_vs_lattice.scenes.jkr import depth_weighted_gamma_fit

#: lattice against FEM on the same domain: the largest relative difference that counts as
#: agreement, per quantity (the project's targets for the cross-check)
TARGETS = {"onset strain": 0.06, "pull-off force": 0.08, "approach branch": 0.02,
           "normalized pull-off": 0.10}


def _verdict(difference, target):
    if difference is None:
        return "-"
    return (f"agrees ({difference:+.1%}, target {target:.0%})" if abs(difference) <= target
            else f"DIFFERS ({difference:+.1%}, target {target:.0%})")


def _ratio(a, b):
    return None if a is None or not b else a / b - 1.0


# ---------------------------------------------------------------------------- wrinkling

#: the lattice wrinkle run on the paper's cell (graded lattice), when committed
PAPER_LATTICE_WRINKLE = "wrinkle-lattice-paper-graded"


def wrinkle_table(lattice, fem_same, fem_paper=None):
    """Onset, waves and period doubling: the lattice and the FEM on the lattice's cell (and the
    FEM on the paper's depth, when given)."""
    p = lattice["params"]
    eq_e = wrinkle_onset_strain(p["Gs"], p["Gf"])
    # waves of the reference cell: its compressed length at onset over the deformed wavelength
    eq_waves = p["L"] * (1 - eq_e) / wrinkle_wavelength(p["h"], p["Gs"], p["Gf"])
    paper_waves = p["L"] * (1 - PAPER["wrinkle_strain"]) / PAPER["wrinkle_wavelength"]
    lr, fr = lattice["result"], fem_same["result"]
    pr = fem_paper["result"] if fem_paper else {}
    last = lr["amplitude_curve"]["strain"][-1]
    doubled = lr["period_doubling_strain"]
    rows = [
        ("onset strain", fmt(lr["critical_strain"]), fmt(fr["critical_strain"]),
         fmt(pr.get("critical_strain")), fmt(eq_e), fmt(PAPER["wrinkle_strain"]),
         _verdict(_ratio(lr["critical_strain"], fr["critical_strain"]), TARGETS["onset strain"])),
        (f"waves in the {p['L']} cell", lr["n_waves"], fr["n_waves"], pr.get("n_waves", "-"),
         f"{eq_waves:.1f}", f"{paper_waves:.1f}", "agrees (same count)" if lr["n_waves"] == fr["n_waves"] else "DIFFERS"),
        ("period-doubling strain", fmt(doubled) if doubled else f"none up to {last:.3f}",
         fmt(fr["period_doubling_strain"]), fmt(pr.get("period_doubling_strain")), "-", "about 0.2",
         _verdict(_ratio(doubled, fr["period_doubling_strain"]), TARGETS["onset strain"])
         if doubled and fr["period_doubling_strain"]
         else "-" if doubled or fr["period_doubling_strain"] is None or fr["period_doubling_strain"] > last
         else "DIFFERS: the lattice's path did not double"),
    ]
    domain = f"{p['L']} x {p['lattice_H']}"
    fem_domain = f"{fem_same['params']['L']} x {fem_same['params']['H']}"
    header = ["quantity", f"lattice {domain}", f"FEM {fem_domain}"]
    if fem_paper:
        header.append(f"FEM {fem_paper['params']['L']} x {fem_paper['params']['H']}")
    else:
        rows = [r[:3] + r[4:] for r in rows]
    return table(header + ["Eq. 3", "paper", "lattice vs FEM"], rows)


# ---------------------------------------------------------------------------------- JKR

def jkr_table(pairs):
    """``pairs``: (R, lattice record, FEM record on the same domain, FEM record on the paper's
    domain or None). Pull-off and the approach branch, lattice against FEM."""
    rows = []
    for R, lat, fem, paper in pairs:
        gamma = fem["result"]["gamma_predicted"]
        lf, ff = lat["result"]["pull_off_force"], fem["result"]["pull_off_force"]
        approach = branch_offsets(lat["result"], fem["result"]).get("approach")
        shift = None if approach is None else -approach[0] / ff   # tension < 0: more tension > 0
        rows.append((f"{R:g}", f"{lat['params']['L']} x {lat['params']['H']}", fmt(lf), fmt(ff),
                     fmt(paper["result"]["pull_off_force"]) if paper else "-",
                     fmt(jkr_pull_off_force(fem["params"]["G"], R, gamma)),
                     _verdict(_ratio(lf, ff), TARGETS["pull-off force"]),
                     _verdict(shift, TARGETS["approach branch"])))
    return table(["R", "domain", "lattice pull-off", "FEM pull-off (same domain)",
                  "FEM, paper domain", "Eq. 5 (predicted gamma)", "pull-off: lattice vs FEM",
                  "approach branch: lattice vs FEM"], rows)


# ------------------------------------------------------------------------------ pull-off

def _pulloff_groups(records):
    """Committed pull-off records paired by solver, grouped by scene family (all but strain and
    eps equal): {label: [(lattice, FEM), ...]}."""
    pairs = {}
    for _, rec in records:
        if rec["scene"] != "pulloff":
            continue
        p = rec["params"]
        key = case_key(p, (*CASE_KEYS, "max_depth"))
        pairs.setdefault(key, {}).setdefault(rec["solver"], []).append(rec)
    groups = {}
    for key, by in sorted(pairs.items()):
        if {"lattice", "fem"} <= by.keys():
            h, R, Gf, Gs, L, H = key[:6]
            label = f"{L:g} x {H:g}, h {h:g}, R {R:g}"
            # the last record of each solver; the FEM's with the lattice's wave count where the
            # FEM ran the cell with more than one
            lat = by["lattice"][-1]
            fem = next((f for f in by["fem"] if wave_count(f) == wave_count(lat)), by["fem"][-1])
            groups.setdefault(label, []).append((lat, fem))
    return groups


def pulloff_table(groups):
    rows = []
    for label, pairs in groups.items():
        strains = sorted({lat["params"]["strain"] for lat, _ in pairs})
        eps = sorted({lat["params"]["eps"] for lat, _ in pairs})
        published = [protocol_of(lat["params"]) == "published" for lat, _ in pairs]
        travels = [f"{t:g}" for t in sorted({lat["params"]["max_depth"]
                                             for (lat, _), pub in zip(pairs, published) if not pub})]
        travels += ["published protocol"] if any(published) else []
        force = [_ratio(lat["result"]["pull_off_force"], fem["result"]["pull_off_force"])
                 for lat, fem in pairs]
        norm = [_ratio(lat["result"]["normalized_pull_off"], fem["result"]["normalized_pull_off"])
                for lat, fem in pairs]
        worst = max(range(len(pairs)), key=lambda i: abs(norm[i]))
        verdict = _verdict(norm[worst], TARGETS["normalized pull-off"])
        # one solver enhanced and the other weakened: the point lies between the travels at which
        # the two solvers' pull-offs turn enhanced; say so, and how close the rest are
        lat, fem = pairs[worst]
        sides = [side_of_one(a["result"]["normalized_pull_off"]) * side_of_one(b["result"]["normalized_pull_off"])
                 for a, b in pairs]
        straddles = sides[worst] < 0
        if straddles and abs(norm[worst]) > TARGETS["normalized pull-off"]:
            same = [abs(d) for side, d in zip(sides, norm) if side > 0]
            q = lat["params"]
            turns = preload_turns(q)
            where = ""
            if {"fem", "lattice"} <= turns.keys():
                (fa, fb), (la, lb) = turns["fem"], turns["lattice"]
                where = (f": the FEM's turns between travel {fa:g} and {fb:g}, the lattice's between {la:g} "
                         f"and {lb:g}, at most {turns_apart(turns['fem'], turns['lattice'])[1]:g} apart")
            verdict += (f" at travel {q['max_depth']:g} (strain {q['strain']:g}, eps {q['eps']:g}), where one "
                        f"solver is enhanced and the other not yet: the travel at which the pull-off turns "
                        f"enhanced differs (pull-off page, preload){where}"
                        + (f"; the other {len(same)} points within {max(same):.1%}" if same else ""))
        rows.append((label, ", ".join(f"{e:g}" for e in strains), ", ".join(f"{e:g}" for e in eps),
                     ", ".join(travels), len(pairs), f"{max(force, key=abs):+.1%}", verdict))
    return table(["cell", "strains", "eps", "travels", "points", "pull-off force: largest lattice vs FEM",
                  "normalized pull-off: largest lattice vs FEM"], rows)


# ------------------------------------------------------------------------ paper's claims

def _sweep_points(name):
    data = load_record(name)
    return [r for r in (data or {}).get("points", []) if "result" in r]


#: how the paper-size design curves indent: the scene's default travel, or the published input's
DEFAULT_TRAVEL = "the scene's default travel (12 from 6 above the highest crest)"
PUBLISHED_TRAVEL = "the published protocol (the published start gap above the highest crest, 15 down, 27.5 up)"
DEFAULT_PROTOCOL = f"FEM, 2022 x 1000, h 4, R 2000, {DEFAULT_TRAVEL}"
PUBLISHED_PROTOCOL = f"FEM, 2022 x 1000, h 4, R 2000, {PUBLISHED_TRAVEL}"


def claims():
    """(claim, this project's number, verdict, protocol and data) for each statement of the paper
    the committed runs can test."""
    rows = []
    lat, name = load_record(PAPER_LATTICE_WRINKLE), PAPER_LATTICE_WRINKLE
    if not lat:
        lat, name = load_record("wrinkle-lattice"), "wrinkle-lattice"
    fem = load_record("wrinkle-fem")
    if lat and fem:
        cell = f"{lat['params']['L']} x {lat['params']['lattice_H']}"
        e_f, e_l = fem["result"]["critical_strain"], lat["result"]["critical_strain"]
        d = _ratio(e_f, PAPER["wrinkle_strain"])
        rows.append(("Sec. 3: wrinkles appear at 2.4 % strain (Eq. 3)",
                     f"FEM {e_f:.4f} (337 x 300), lattice {e_l:.4f} ({cell})",
                     _verdict(d, TARGETS["onset strain"]), f"`wrinkle-fem`, `{name}`"))
        w = fem["result"]["wavelength"]
        rows.append(("Sec. 3: wavelength 41.1 at onset", f"FEM {w:.2f}, lattice {lat['result']['wavelength']:.2f}",
                     _verdict(_ratio(w, PAPER["wrinkle_wavelength"]), TARGETS["onset strain"]),
                     f"`wrinkle-fem`, `{name}`"))
        doubling, lattice_doubling = fem["result"]["period_doubling_strain"], lat["result"]["period_doubling_strain"]
        if lattice_doubling:
            rows.append(("Sec. 3: period doubling near 20 % strain",
                         f"FEM {fmt(doubling)} (337 x 300); lattice {fmt(lattice_doubling)} ({cell})",
                         _verdict(_ratio(doubling, 0.2), 0.10) + "; lattice vs FEM "
                         + _verdict(_ratio(lattice_doubling, doubling), TARGETS["onset strain"]),
                         f"`wrinkle-fem`, `{name}`"))
        else:
            rows.append(("Sec. 3: period doubling near 20 % strain",
                         f"FEM {fmt(doubling)} (337 x 300); lattice none up to "
                         f"{lat['result']['amplitude_curve']['strain'][-1]:.3f} ({cell})",
                         _verdict(_ratio(doubling, 0.2), 0.10) + "; lattice not reached",
                         f"`wrinkle-fem`, `{name}`"))
    for name in ("jkr-lattice", "jkr-lattice-paper-R90", "jkr-lattice-paper-R200", "jkr-lattice-paper-R400"):
        jkr = load_record(name)
        if jkr:
            p = jkr["params"]
            g = depth_weighted_gamma_fit(jkr["result"], p["G"], p["R"])
            rows.append(("Sec. 4: Eq. 4 fits the lattice's P(a) with gamma = 1.76",
                         f"lattice gamma {g:.3f} (depth-weighted fit; R = {p['R']:g}, {p['L']} x {p['H']})",
                         _verdict(_ratio(g, PAPER["gamma_fit"]), TARGETS["pull-off force"]), f"`{name}`"))
    for R, fem in ((90, "jkr-fem-R90"), (200, "jkr-fem"), (400, "jkr-fem-R400")):
        for solver, name, where in (("FEM", fem, ""), ("lattice", f"jkr-lattice-paper-R{R}", " (graded)")):
            rec = load_record(name)
            if rec:
                P = rec["result"]["pull_off_force"]
                paper = jkr_pull_off_force(rec["params"]["G"], R, PAPER["gamma_fit"])
                rows.append((f"Sec. 4, Fig. 3e: pull-off follows Eq. 5, R = {R}",
                             f"{solver} {P:.2f} on 1000 x 800{where}, Eq. 5 with gamma 1.76: {paper:.2f}",
                             _verdict(_ratio(P, paper), TARGETS["pull-off force"]), f"`{name}`"))
    for curve, key, fixed in (("pulloff-strain-sweep-fem", "strain", ("eps", 0.1)),
                              ("pulloff-eps-sweep-fem", "eps", ("strain", 0.1))):
        by_protocol = [(name, protocol, sorted(_sweep_points(name), key=lambda r: r["params"][key]))
                       for name, protocol in ((curve, DEFAULT_PROTOCOL), (f"{curve}-published", PUBLISHED_PROTOCOL))]
        readings = {}
        for name, protocol, points in by_protocol:
            for rec in points:
                x = rec["params"][key]
                reading = paper_pulloff_reading(key, x, rec["result"]["normalized_pull_off"])
                if reading:
                    readings.setdefault(x, []).append((name, protocol, rec, reading))
        # each reading under both protocols, side by side
        for x in sorted(readings):
            published = next((r for r in readings[x] if r[1] == PUBLISHED_PROTOCOL), None)
            for name, protocol, rec, reading in readings[x]:
                text, _, verdict = reading.rpartition(": ")
                rows.append((f"Sec. 5: normalized pull-off {text} at {key} {x:g} ({fixed[0]} {fixed[1]:g})",
                             f"{rec['result']['normalized_pull_off']:.3f}",
                             _protocol_verdict(verdict.startswith("agrees"), protocol == PUBLISHED_PROTOCOL,
                                               None if published is None else
                                               published[3].rpartition(": ")[2].startswith("agrees"),
                                               "the reading depends on the travel, which the paper does "
                                               "not state (travel study, pull-off page)"),
                             f"{protocol}; `{name}`"))
        for name, protocol, points in by_protocol:
            if key == "eps" and len(points) >= 2:
                shown, holds = paper_crossover_reading([r["params"]["eps"] for r in points],
                                                       [r["result"]["normalized_pull_off"] for r in points])
                rows.append(("Sec. 5.3: crossover from weakening to enhancing near eps 0.5", shown,
                             "-" if holds is None else "agrees" if holds else "DISAGREES", f"{protocol}; `{name}`"))
            if key == "strain":
                reading = doubling_reading(points)
                if reading:
                    shown, holds = reading
                    rows.append(("Sec. 5.2: period doubling changes the adhesion little", shown,
                                 "agrees" if holds else "DISAGREES", f"{protocol}; `{name}`"))
    runs = [(name, protocol, rec) for name, protocol in (("pulloff-fem-sec51", DEFAULT_TRAVEL),
                                                         ("pulloff-fem-sec51-published", PUBLISHED_TRAVEL))
            if (rec := load_record(name))]
    readings = [(name, protocol, sec51_reading(rec["result"])) for name, protocol, rec in runs]
    published = next((r for name, protocol, r in readings if protocol == PUBLISHED_TRAVEL), None)
    for k, claim in enumerate(r[0] for r in (readings[0][2] if readings else [])):
        for name, protocol, reading in readings:
            _, shown, holds = reading[k]
            verdict = _protocol_verdict(holds, protocol == PUBLISHED_TRAVEL,
                                        None if published is None else published[k][2],
                                        "the contact is smaller than the paper's at the scene's travel, "
                                        "which the paper does not state (travel study, pull-off page)")
            rows.append((f"Sec. 5.1: {claim}", shown, verdict,
                         f"FEM, 2022 x 1000, h 2, eps 0.5, strain 0.15, {protocol}; `{name}`"))
    return rows


def _protocol_verdict(holds, published, published_holds, unstated):
    """The checklist's verdict on a reading of the paper: agrees, or DISAGREES with the reason:
    under the published protocol too (``published``), at the scene's shallower travel with the
    published protocol's verdict beside it (``published_holds``, None where no such run is
    committed), else ``unstated``."""
    if holds:
        return "agrees"
    if published:
        return "DISAGREES under the published protocol too"
    if published_holds is not None:
        return ("DISAGREES: at the scene's shallower travel; under the published protocol it "
                + ("agrees" if published_holds else "disagrees too") + " (next row)")
    return f"DISAGREES: {unstated}"


# ---------------------------------------------------------------------------------- page

def _jkr_pairs():
    """(R, lattice, FEM on the same domain, FEM on the paper's domain) of the committed JKR runs:
    the reduced domain, then the paper's (the lattice graded, `jkr-lattice-paper-R*`), whose
    same-domain FEM run is the paper-domain one."""
    out = []
    for R, lat, fem, paper in ((90, "jkr-lattice-R90-200x100", "jkr-fem-R90-200x100", "jkr-fem-R90"),
                               (200, "jkr-lattice", "jkr-fem-same-domain", "jkr-fem"),
                               (400, "jkr-lattice-R400-200x100", "jkr-fem-R400-200x100", "jkr-fem-R400"),
                               (90, "jkr-lattice-paper-R90", "jkr-fem-R90", None),
                               (200, "jkr-lattice-paper-R200", "jkr-fem", None),
                               (400, "jkr-lattice-paper-R400", "jkr-fem-R400", None)):
        recs = [load_record(n) for n in (lat, fem)] + [paper and load_record(paper)]
        if recs[0] and recs[1]:
            out.append((R, *recs))
    return out


def page(quick, links):
    """The first page's Markdown; ``links``: (file, title) of the detail pages."""
    index = " · ".join(f"[{title}]({name})" for name, title in links)
    if quick:
        wrinkle = wrinkle_table(run_quick("wrinkle", "lattice", WRINKLE_QUICK),
                                run_quick("wrinkle", "fem", WRINKLE_QUICK))
        jkr_rec = {s: run_quick("jkr", s, JKR_QUICK) for s in ("lattice", "fem")}
        jkr = jkr_table([(JKR_QUICK["R"], jkr_rec["lattice"], jkr_rec["fem"], None)])
        pull = {s: run_quick("pulloff", s, PULLOFF_QUICK) for s in ("lattice", "fem")}
        p = pull["lattice"]["params"]
        pulloff = pulloff_table({f"{p['L']} x {p['H']}, h {p['h']}, R {p['R']:g}":
                                 [(pull["lattice"], pull["fem"])]})
        scope = ("Small scenes, run (and cached) on the spot in a few minutes: they test that both "
                 "solvers agree, not the paper's numbers, which need the paper's sizes "
                 "(`fem-vs-lattice report`).")
        claim_text = ""
    else:
        lat, same, paper = (load_record(n) for n in ("wrinkle-lattice", "wrinkle-fem-H30-seed1", "wrinkle-fem"))
        wrinkle = wrinkle_table(lat, same, paper) if lat and same else "No committed wrinkle runs.\n"
        graded = load_record(PAPER_LATTICE_WRINKLE)
        if graded and paper:
            g = graded["size"]
            wrinkle += (f"\nOn the paper's cell, the lattice graded ({g['atoms']:,} atoms: "
                        f"{graded['params']['fine_rows']} rows at spacing 1 under the surface, coarser "
                        f"to spacing {graded['params']['coarsest_spacing']} below; `{PAPER_LATTICE_WRINKLE}`), "
                        "against the FEM on the paper's 337 x 300 (the lattice's 336 holds the same 8 "
                        "wrinkles; 337 is prime, no coarse spacing divides it):\n\n"
                        + wrinkle_table(graded, paper))
        jkr = jkr_table(_jkr_pairs())
        pulloff = pulloff_table(_pulloff_groups(committed_records()))
        scope = ("The committed runs in `reports/data/`, each made by the command its detail page "
                 "gives. The uniform lattice runs reduced domains; on the paper's domains the lattice "
                 "is graded (spacing 1 in the top rows, coarser below), where it has been run (the "
                 "wrinkling cell, the JKR block); the FEM runs both, so the FEM on the paper's domain "
                 "links the two.")
        claim_text = ("\n## The paper's claims\n\n"
                      + table(["claim", "this project", "verdict", "protocol, data"], claims()))
    targets = ", ".join(f"{k} {v:.0%}" for k, v in TARGETS.items())
    return (f"Can a lattice simulation of a soft adhesive be trusted? Per scene: the lattice (LAMMPS) "
            f"against the FEM on the same domain, the closed form and the paper. {scope} Targets, "
            f"lattice against FEM: {targets} (approach branch: mean force offset in contact over the "
            f"FEM's pull-off).\n\nDetail pages: {index}.\n\n"
            "## Wrinkling of a stiff film (paper Sec. 3, Fig. 2)\n\n" + wrinkle
            + "\n![amplitude against strain, both solvers](wrinkle-amplitude.png)\n\n"
            "## Cylindrical JKR adhesion (Sec. 4, Fig. 3)\n\n" + jkr
            + "\n![force against depth and contact half-width, both solvers](jkr-curves.png)\n\n"
            "## Pull-off of a wrinkled surface (Sec. 5, Fig. 5)\n\n" + pulloff
            + "\n![force against depth, both solvers](pulloff-curves.png)\n" + claim_text)
