"""Report section: the agreement summary, every headline number from the lattice, the FEM, the
formulas and the paper in one table.

It reads whatever run records are committed in reports/data/ (a record is a `run --json`
output; a cross-check file holds {"fem": ..., "lattice": ...}; a sweep file {"points": [...]}),
so a new committed run appears here without editing this module. In --quick mode it reads the
quick report's runs from the cache instead (the same scenes the other sections run).
"""
from __future__ import annotations

import glob
import os

from fem_vs_lattice.physics.references import (jkr_pull_off_contact_radius, jkr_pull_off_force, wrinkle_onset_strain,
                         wrinkle_wavelength)
from fem_vs_lattice.report.tools import PAPER, REPORTS, fmt, rel, table
from fem_vs_lattice.results import read_json
from fem_vs_lattice.scenes.jkr import depth_weighted_gamma_fit
from fem_vs_lattice.scenes.registry import get_scene

#: the paper's reading of its design curves (Sec. 5.2-5.3; qualitative, no numbers given): the
#: normalized pull-off (wrinkled / flat) at a point, as above, below or about 1
PAPER_PULLOFF = {
    ("strain", 0.05): ("above", "enhanced"),
    ("strain", 0.1): ("below", "weakened"),
    ("strain", 0.15): ("below", "plateau"),
    ("strain", 0.2): ("below", "plateau"),
    ("eps", 0.25): ("below", "weakened"),
    ("eps", 0.5): ("about", "crossover"),
    ("eps", 1.0): ("above", "enhanced"),
}
_RELATION_TEXT = {"above": "> 1", "below": "< 1", "about": "about 1"}
#: how near 1 counts as "about 1" (the paper gives no number; this is our reading of its figure)
ABOUT_ONE = 0.1
#: the paper's "critical eps of about 0.5" (Sec. 5.3) between weakening and enhancing, read as: the
#: crossover lies nearer 0.5 than its neighbours on the paper's eps grid, 0.25 and 0.75
PAPER_CROSSOVER_EPS = (0.5, 0.375, 0.625)
#: the paper's "periodical doubling (20 % compressive strain) will not change the adhesion a lot
#: compared to the sinusoidal wrinkles" (Sec. 5.2), read as: the normalized pull-off of the
#: doubled cell within this of the last sinusoidal one's (our reading; the paper gives no number)
PAPER_DOUBLING_CHANGE = 0.1


def crossover(xs, ys, level=1.0):
    """The first x at which the piecewise-linear curve through the points (xs ascending) reaches
    ``level`` from below or above; None if it stays on one side."""
    for i, (x0, y0) in enumerate(zip(xs, ys)):
        if y0 == level:
            return x0
        if i + 1 < len(xs) and (y0 - level) * (ys[i + 1] - level) < 0:
            return x0 + (level - y0) * (xs[i + 1] - x0) / (ys[i + 1] - y0)
    return None


def paper_crossover_reading(xs, ys):
    """The design curve over eps (xs ascending, ys normalized pull-off) against the paper's
    critical eps: (what the curve shows, holds: True / False / None when it does not cross 1)."""
    paper, low, high = PAPER_CROSSOVER_EPS
    x = crossover(xs, ys)
    if x is None:
        return f"no crossover of 1 over eps {xs[0]:g} to {xs[-1]:g} (paper: about {paper:g})", None
    return (f"normalized pull-off crosses 1 at eps = {x:.3f} (linear between points; paper: about "
            f"{paper:g}, read as {low:g} to {high:g})", low <= x <= high)


def paper_pulloff_reading(key, value, normalized=None):
    """The paper's reading at ``key`` (strain or eps) = ``value`` of its h = 4 design curves (the
    other parameter at its Sec. 5.2 value), with whether ``normalized`` agrees; None if the paper
    says nothing there."""
    entry = PAPER_PULLOFF.get((key, value))
    if entry is None:
        return None
    relation, word = entry
    text = f"{_RELATION_TEXT[relation]} ({word})"
    if normalized is None:
        return text
    holds = {"above": normalized > 1.0, "below": normalized < 1.0,
             "about": abs(normalized - 1.0) <= ABOUT_ONE}[relation]
    return f"{text}: {'agrees' if holds else 'DISAGREES'} ({normalized:.3f})"


def _is_record(data):
    return isinstance(data, dict) and {"scene", "solver", "params", "result"} <= data.keys()


def committed_records(data_dir=None):
    """Every run record in the data folder, with the file it came from: (file stem, record).
    A file is a record, a sweep {"points": [...]}, a cross-check {solver: record} or a sweep per
    solver {solver: {"points": [...]}}."""
    out = []
    for path in sorted(glob.glob(os.path.join(data_dir or os.path.join(REPORTS, "data"), "*.json"))):
        stem = os.path.splitext(os.path.basename(path))[0]
        data = read_json(path)
        if not isinstance(data, dict):
            continue
        if _is_record(data):
            out.append((stem, data))
        elif isinstance(data.get("points"), list):
            out.extend((f"{stem}[{i}]", r) for i, r in enumerate(data["points"]) if _is_record(r))
        else:
            for k, r in data.items():
                if _is_record(r):
                    out.append((f"{stem}:{k}", r))
                elif isinstance(r, dict) and isinstance(r.get("points"), list):  # {solver: sweep}
                    out.extend((f"{stem}:{k}[{i}]", p) for i, p in enumerate(r["points"]) if _is_record(p))
    return out


def _domain(rec):
    p = rec["params"]
    return f"{p['L']} x {p.get('lattice_H', p.get('H'))}"


def _coarsest(rec):
    """The coarsest lattice spacing of a run (1: the uniform lattice, or the FEM)."""
    return rec["params"].get("coarsest_spacing", 1)


def _wrinkle_rows(records):
    """Paper bilayer (Gf/Gs = 100, h = 2): each lattice run against the FEM run on a cell of the
    same depth (of several, the file listed last; sweep points are not paired)."""
    paper = dict(Gs=2.0, Gf=200.0, h=2)

    def depth(rec):
        return rec["params"].get("lattice_H") if rec["solver"] == "lattice" else rec["params"].get("H")

    runs = [(stem, rec) for stem, rec in records if rec["scene"] == "wrinkle" and "[" not in stem
            and all(float(rec["params"][k]) == v for k, v in paper.items())]
    eq_e, eq_l = wrinkle_onset_strain(2.0, 200.0), wrinkle_wavelength(2, 2.0, 200.0)
    rows = []
    for lat in [(s, r) for s, r in runs if r["solver"] == "lattice"]:
        same = [(s, r) for s, r in runs if r["solver"] == "fem" and depth(r) == depth(lat[1])]
        fem = same[-1] if same else (None, None)
        graded = " graded" if _coarsest(lat[1]) > 1 else ""
        depths = " / ".join(f"{s} {_domain(item[1])}" for s, item in ((f"lattice{graded}", lat), ("FEM", fem))
                            if item[1])
        for label, key, formula, paper_value in (
                ("onset strain", "critical_strain", eq_e, PAPER["wrinkle_strain"]),
                ("wavelength at onset (deformed)", "wavelength", eq_l, PAPER["wrinkle_wavelength"]),
                ("period-doubling strain", "period_doubling_strain", None, 0.2)):
            lv = lat[1]["result"].get(key)
            fv = fem[1]["result"].get(key) if fem[1] else None
            # a path that found no period doubling says how far it went
            shown = (f"none to {lat[1]['params']['strain_max']:g}" if lv is None and key == "period_doubling_strain"
                     else fmt(lv))
            rows.append((f"wrinkle ({depths}): {label}", shown, fmt(fv), fmt(formula), fmt(paper_value),
                         rel(lv, fv), rel(fv, formula), rel(lv, paper_value),
                         ", ".join(s for s, _ in (lat, fem) if s)))
    return rows


def _jkr_rows(records):
    """Per R and domain: pull-off force and radius; gamma from the R = 200 paper-domain runs."""
    groups = {}
    for stem, rec in records:
        if rec["scene"] != "jkr":
            continue
        p = rec["params"]
        if (p["G"], p["lam"], p["eps"], p["sigma"], p["rc"]) != (2.0, 40.0, 0.5, 1.5, 6.0):
            continue  # extreme cases live in the stability matrix
        group = groups.setdefault((float(p["R"]), _domain(rec)), {})
        # one record per solver: the first file, but the uniform lattice over a graded one
        if rec["solver"] not in group or _coarsest(rec) < _coarsest(group[rec["solver"]][1]):
            group[rec["solver"]] = (stem, rec)
    rows, gamma_rows = [], []
    for (R, domain), by_solver in sorted(groups.items()):
        lat, fem = by_solver.get("lattice"), by_solver.get("fem")
        any_rec = (lat or fem)[1]
        gamma = any_rec["result"]["gamma_predicted"]
        files = ", ".join(s for s, _ in filter(None, (lat, fem)))
        for label, key, formula, paper_value in (
                ("pull-off force", "pull_off_force", jkr_pull_off_force(2.0, R, gamma),
                 jkr_pull_off_force(2.0, R, PAPER["gamma_fit"])),
                ("contact radius at pull-off", "pull_off_contact_radius",
                 jkr_pull_off_contact_radius(2.0, R, gamma),
                 jkr_pull_off_contact_radius(2.0, R, PAPER["gamma_fit"]))):
            lv = lat[1]["result"][key] if lat else None
            fv = fem[1]["result"][key] if fem else None
            rows.append((f"JKR R = {R:g}, {domain}: {label}", fmt(lv), fmt(fv), fmt(formula),
                         fmt(paper_value), rel(lv, fv), rel(fv, formula), rel(lv, paper_value), files))
        lv, fv = (depth_weighted_gamma_fit(rec[1]["result"], rec[1]["params"]["G"], R) if rec else None
                  for rec in (lat, fem))
        gamma_rows.append((f"JKR R = {R:g}, {domain}: gamma from the Eq. 4 fit (depth-weighted)", fmt(lv), fmt(fv),
                           fmt(gamma), fmt(PAPER["gamma_fit"]), rel(lv, fv), rel(fv, gamma),
                           rel(lv, PAPER["gamma_fit"]), files))
    return gamma_rows + rows


def protocol_of(p):
    """The protocol a pull-off run's parameters name; "default" where they name none (records
    made before the option existed)."""
    return p.get("protocol") or "default"


def _indentation(p, defaults):
    """How a pull-off run indented, where not as the scene's ``defaults`` (its resolved
    parameters): the published protocol, or the default one's start gap and travel; "" for the
    scene's own."""
    if protocol_of(p) == "published":
        return ", published protocol"
    gap, travel = (p.get(k, defaults[k]) for k in ("initial_gap", "max_depth"))
    if (gap, travel) == (defaults["initial_gap"], defaults["max_depth"]):
        return ""
    return f", travel {travel:g} from {gap:g} above the crest"


def _pulloff_rows(records):
    """Pull-off force and normalized pull-off (wrinkled / flat) per pull-off case (bilayer,
    strain, eps, domain and indentation), lattice and FEM side by side where both ran it."""
    groups, defaults = {}, get_scene("pulloff").resolve("fem", {})
    for stem, rec in records:
        if rec["scene"] == "pulloff":
            p = rec["params"]
            key = (tuple(float(p[k]) for k in ("strain", "eps", "h", "R", "Gf", "Gs"))
                   + (_domain(rec), _indentation(p, defaults)))
            groups.setdefault(key, {}).setdefault(rec["solver"], (stem, rec))
    rows = []
    for (strain, eps, h, R, Gf, Gs, domain, indentation), by_solver in sorted(groups.items()):
        lat, fem = by_solver.get("lattice"), by_solver.get("fem")
        files = ", ".join(s for s, _ in filter(None, (lat, fem)))
        # the paper's readings are of its own scene (h = 4, R = 2000, Sec. 5.2), not of reduced ones
        paper_scene = h == 4 and R == 2000
        fv = fem[1]["result"]["normalized_pull_off"] if fem else None
        paper = paper_scene and ((paper_pulloff_reading("strain", strain, fv) if eps == 0.1 else None)
                                 or (paper_pulloff_reading("eps", eps, fv) if strain == 0.1 else None))
        label = f"pull-off: strain {strain:g}, eps {eps:g}, h {h:g}, Gf/Gs {Gf / Gs:g}, R {R:g}, {domain}{indentation}"
        for what, key, paper_value in (("pull-off force", "pull_off_force", None),
                                       ("normalized pull-off", "normalized_pull_off", paper)):
            lv = lat[1]["result"][key] if lat else None
            fv = fem[1]["result"][key] if fem else None
            rows.append((f"{label}: {what}", fmt(lv), fmt(fv), "-", paper_value or "-", rel(lv, fv),
                         "-", "-", files))
    return rows


def section(quick, where):
    if quick:
        return ("## Agreement summary\n\nThe quick report's scenes are too small for the paper's "
                "headline numbers; see the sections below, and `fem-vs-lattice report` for the "
                "summary of the committed paper-size runs.\n")
    records = committed_records()
    rows = _wrinkle_rows(records) + _jkr_rows(records) + _pulloff_rows(records)
    return ("## Agreement summary\n\n"
            "Every headline number of the committed runs in `reports/data/` (the file each comes "
            "from is in the last column; each file's command is in its section below). Formula: "
            "Eq. 3 (wrinkling); Eqs. 5-6 with gamma predicted from the lattice's structure "
            "(JKR). Paper: the published values; for JKR, Eqs. 5-6 with the paper's fitted "
            "gamma = 1.76. The JKR and pull-off rows compare lattice and FEM on the same domain; the wrinkle "
            "rows give each solver's domain L x H (the lattice runs a reduced depth: see the depth study).\n\n"
            + table(["quantity", "lattice", "FEM", "formula", "paper", "lattice vs FEM",
                     "FEM vs formula", "lattice vs paper", "data"], rows))
