"""Report section: adhesion of a wrinkled surface (scene `pulloff`, paper Sec. 5): the cross-check
scene run by both solvers, the FEM at the paper's size and the FEM design curves."""
from __future__ import annotations

import os

import numpy as np

from fem_vs_lattice.physics.contact import contact_jumps, max_contact_half_width
from fem_vs_lattice.provenance import path_reuse
from fem_vs_lattice.scenes.cases import CROSSCHECK, CROSSCHECK_FEM, PULLOFF_QUICK
from fem_vs_lattice.scenes.cases import PULLOFF_SMALL as SMALL  # the sweeps' and the ladder's scene
from fem_vs_lattice.report import preload_map
from fem_vs_lattice.report.summary import (PAPER_DOUBLING_CHANGE, paper_crossover_reading, paper_pulloff_reading,
                                           protocol_of)
from fem_vs_lattice.physics.surface import PERIOD_DOUBLING_RATIO, dominant_wave_count, period_doubling_ratio
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.report.tools import (PAPER, code_versions, fmt, load_record, plt, rel, run_command, run_quick,
                                         save, side_of_one, table)
from fem_vs_lattice.results import write_figure

SNAPSHOTS = "python -m fem_vs_lattice.studies.benchmarks.pulloff_snapshots"

QUICK = PULLOFF_QUICK
#: the cross-check scenes, each {"fem": <run json>, "lattice": <run json>}: (label, data file,
#: parameters, {solver: its own settings})
CROSSCHECKS = (("cross-check", "pulloff-crosscheck", CROSSCHECK,
                {"fem": CROSSCHECK_FEM, "lattice": {}}),
               ("small cross-check", "pulloff-crosscheck-small", SMALL, {"fem": CROSSCHECK_FEM, "lattice": {}}))
#: committed FEM runs at the paper's size (label, data file)
PAPER_POINTS = (("FEM, Sec. 5.1 (h = 2, eps = 0.5, strain 0.15)", "pulloff-fem-sec51"),
                ("FEM, Sec. 5.1, published protocol", "pulloff-fem-sec51-published"))
#: design curves (each file {"points": [run record, ...]}): file, the parameter along it, the
#: paper's reading, the points it should hold (Fig. 5c and Fig. 6d) and the file of the same curve
#: under the other protocol, drawn on the same axes (the published protocol's files)
_STRAIN_READING = "paper (Fig. 5c): enhanced at 5 %, weakened at 10 %, plateau above 10 %"
_EPS_READING = "paper (Fig. 6d): weakened for small eps, enhanced for large eps, crossover near 0.5"
SWEEPS = (("pulloff-strain-sweep-fem", "strain", _STRAIN_READING, (0, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2), None),
          ("pulloff-eps-sweep-fem", "eps", _EPS_READING, (0.1, 0.25, 0.5, 0.75, 1.0), None),
          ("pulloff-strain-sweep-fem-published", "strain", _STRAIN_READING, (0, 0.05, 0.1, 0.15, 0.2),
           "pulloff-strain-sweep-fem"),
          ("pulloff-eps-sweep-fem-published", "eps", _EPS_READING, (0.1, 0.25, 0.5, 1.0), "pulloff-eps-sweep-fem"))


def section(quick, where):
    failures = {}
    quick_overrides = {s: get_scene("pulloff").overrides_for(s, QUICK) for s in ("fem", "lattice")}
    if quick:
        scenes = {"quick scene": {}}
        for s in ("lattice", "fem"):
            try:
                scenes["quick scene"][s] = run_quick("pulloff", s, QUICK)
            except Exception as exc:   # a solver that stops is reported with its message
                failures[s] = f"{type(exc).__name__}: {exc}"
        commands = [run_command("pulloff", o, s) for s, o in quick_overrides.items()]
        paper, sweeps, travel = {}, {}, None
    else:
        scenes = {label: {s: rec[s] for s in ("lattice", "fem") if s in rec}
                  for label, name, _, _ in CROSSCHECKS if (rec := load_record(name))}
        commands = [run_command("pulloff", {**params, **own[s]}, s)
                    for _, _, params, own in CROSSCHECKS for s in ("fem", "lattice")]
        paper = {label: rec for label, name in PAPER_POINTS if (rec := load_record(name))}
        sweeps = {name: (key, reading, values, rec) for name, key, reading, values, _ in SWEEPS
                  if (rec := load_record(name))}
        travel = load_record("pulloff-paper-travel")
    full = "" if quick else (_sec51(paper) + _point_cost(sweeps) + _paper_curves(sweeps, where) + _mesh_check(sweeps)
                             + _travel(travel, sweeps) + preload_map.section(where) + _small_sweeps(where) + _preload(where)
                             + _snapshots(where))
    return _section(scenes, paper, sweeps, travel, where, commands) + full + "".join(
        f"\n**{s} run failed** ({run_command('pulloff', quick_overrides[s], s)}): {m}\n" for s, m in failures.items())


#: sweeps of the small cross-check scene by both solvers: (key, title, files); a file is either
#: {solver: {"points", "failures"}} or one per solver, as `fem-vs-lattice sweep` writes it
SMALL_SWEEPS = (("eps", "over eps", ("pulloff-crosscheck-eps-sweep-fem", "pulloff-crosscheck-eps-sweep-lattice")),
                ("strain", "over strain (the Fig. 5c analog at this size)",
                 ("pulloff-small-strain-sweep-fem", "pulloff-small-strain-sweep-lattice")))


def _small_sweeps(where):
    text = ""
    for key, title, names in SMALL_SWEEPS:
        points, failures = {}, []
        for name in names:
            data = load_record(name)
            if not data:
                continue
            if "points" in data:           # one solver, from `fem-vs-lattice sweep`
                runs = [r for r in data["points"] if "result" in r]
                points.setdefault(data["solver"], []).extend(runs)
                failures += [f"{data['solver']} at {r['overrides']}: {r['error']}"
                             for r in data["points"] if "error" in r]
            else:
                for solver, d in data.items():
                    points.setdefault(solver, []).extend(d["points"])
                    failures += [f"{solver} at {key} = {f[key]}: {f['error']}" for f in d["failures"]]
        if points:
            files = ", ".join(f"`reports/data/{n}.json`" for n in names)
            text += _two_solver_sweep(key, title, points, failures, where, files)
    return text


#: the preload studies of the cross-check scenes, both solvers, the travel varied: (title,
#: scene, figure, files). A file is a sweep over the travel (`fem-vs-lattice sweep`; more than one
#: per solver: travels run apart) or a cross-check record {solver: record}
PRELOAD_STUDIES = (
    ("small cross-check scene", SMALL, "pulloff-small-preload.png",
     ("pulloff-small-preload-fem", "pulloff-small-preload-fem-deep", "pulloff-small-preload-fem-mid",
      "pulloff-small-preload-fem-fine", "pulloff-small-preload-lattice", "pulloff-small-preload-lattice-shallow",
      "pulloff-small-preload-lattice-deep", "pulloff-small-preload-lattice-mid",
      "pulloff-small-preload-lattice-fine")),
    ("cross-check scene 337 x 30", CROSSCHECK, "pulloff-crosscheck-preload.png",
     ("pulloff-crosscheck", "pulloff-crosscheck-preload-fem-travel6.2", "pulloff-crosscheck-preload-fem",
      "pulloff-crosscheck-preload-lattice")),
)


def _preload_runs(names):
    """The points of the files ``names`` by solver, sorted by travel, and the travels that failed
    in every file of their solver (as text). A point without the protocol's record (a record from
    before it existed) is left out: the study reads its deepest point and preload."""
    runs, failures = {}, []
    for name in names:
        data = load_record(name)
        if not data:
            continue
        sweeps = [data] if "points" in data else [{"solver": solver, "points": [data[solver]]}
                                                  for solver in ("fem", "lattice") if solver in data]
        for sweep in sweeps:
            points = [r for r in sweep["points"] if "result" in r and r["result"].get("protocol")]
            runs[sweep["solver"]] = sorted(runs.get(sweep["solver"], []) + points,
                                           key=lambda r: r["params"]["max_depth"])
            failures += [(sweep["solver"], float(r["overrides"]["max_depth"]), r["error"])
                         for r in sweep["points"] if "error" in r]
    # a travel that failed in one file and was run again in another is a result
    failures = [f"{solver} at travel {travel:g}: {error}" for solver, travel, error in failures
                if not any(r["params"]["max_depth"] == travel for r in runs.get(solver, []))]
    return runs, failures


def _by_travel(runs):
    by_travel = {}
    for solver, recs in runs.items():
        for r in recs:
            by_travel.setdefault(r["params"]["max_depth"], {})[solver] = r["result"]
    return by_travel


#: the parameters that make two pull-off runs the same physical case for both solvers (the
#: travel aside): a solver's own settings (mesh, grading) are left out
CASE_KEYS = ("h", "R", "Gf", "Gs", "L", "H", "strain", "eps")


def case_key(p, keys=CASE_KEYS):
    """The case of a pull-off run's parameters ``p``: the values of ``keys`` and the protocol."""
    return (*(float(p[k]) for k in keys), protocol_of(p))


def same_case(p, q):
    """Whether two pull-off runs' parameters are the same case (`CASE_KEYS`, the protocol)."""
    return case_key(p) == case_key(q)


def preload_turns(params):
    """`enhancement_turns` of the committed preload study's points of the case ``params``
    (`same_case`; {} where the study has none)."""
    runs = {}
    for _, _, _, names in PRELOAD_STUDIES:
        for solver, recs in _preload_runs(names)[0].items():
            runs.setdefault(solver, []).extend(r for r in recs if same_case(r["params"], params))
    return enhancement_turns(_by_travel(runs))


def _preload(where):
    return "".join(_preload_study(*study, where) for study in PRELOAD_STUDIES)


def _preload_study(title, scene, figure, names, where):
    """Normalized pull-off against how deep the cylinder went (the deepest point below the
    highest crest; the table adds the preload, the largest compressive force before retraction),
    both solvers on a cross-check scene, the travel varied."""
    runs, failures = _preload_runs(names)
    if not runs:
        return ""
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for solver, recs in runs.items():
        ax.plot([r["result"]["protocol"]["deepest_below_crest"] for r in recs],
                [r["result"]["normalized_pull_off"] for r in recs], "o-", label=solver)
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set_xlabel("deepest point below the highest crest (r0)")
    ax.set_ylabel("normalized pull-off")
    ax.legend(fontsize=8)
    save(fig, where, figure)
    by_travel = _by_travel(runs)
    rows, apart = [], []
    for travel, by in sorted(by_travel.items()):
        lat, fem = by.get("lattice"), by.get("fem")
        cells = []
        # a contact that stayed tensile: its largest force is the start's round-off, below 0
        cells += [fmt(max(0.0, r["protocol"]["largest_compressive_force"])) if r else "-" for r in (lat, fem)]
        cells += [fmt(r["protocol"]["largest_contact_half_width"]) if r else "-" for r in (lat, fem)]
        d = (lat["normalized_pull_off"] / fem["normalized_pull_off"] - 1) if lat and fem else None
        if d is not None:
            apart.append(abs(d))
        rows.append((f"{travel:g}", f"{(lat or fem)['protocol']['deepest_below_crest']:.2f}", *cells,
                     *(fmt(r["normalized_pull_off"]) if r else "-" for r in (lat, fem)),
                     "-" if d is None else f"{d:+.1%}"))
    verdict = (f"Where both solvers reached a travel, their normalized pull-offs differ by at most "
               f"{max(apart):.1%} (target 10 %)." if apart else "No travel was reached by both solvers.")
    verdict += _enhancement_onset(by_travel)
    command = run_command("pulloff", {**scene, "max_depth": "T"}).replace("--set max_depth=T", "--vary max_depth=...")
    return (f"\n### Preload: normalized pull-off against how deep the cylinder went ({title})\n\n"
            + verdict + " The travel from the start (6 above the highest "
            "crest) sets how deep the cylinder goes and the preload (the largest compressive force "
            "before retraction; 0 where the contact stayed tensile throughout); files "
            + ", ".join(f"`reports/data/{n}.json`" for n in names)
            + f", command `{command.replace('run pulloff', 'sweep pulloff')}` (the FEM's with "
            + " ".join(f"`--set {k}={v}`" for k, v in CROSSCHECK_FEM.items()) + ").\n\n"
            + table(["travel", "deepest below crest", "preload lattice", "FEM", "largest contact "
                     "half-width lattice", "FEM", "normalized lattice", "FEM", "lattice vs FEM"], rows)
            + "".join(f"\n- stopped: {m}\n" for m in failures)
            + f"\n![normalized pull-off against preload, both solvers, {title}]({figure})\n")


def enhancement_turns(by_travel):
    """{solver: (a, b)}: the travels either side of the first crossing of 1 of each solver's
    normalized pull-off, over ``{travel: {solver: result}}``; a solver that never crosses is
    left out. Where both cross, their turns lie between `turns_apart` of each other."""
    turns = {}
    for solver in ("fem", "lattice"):
        pts = [(t, by[solver]["normalized_pull_off"]) for t, by in sorted(by_travel.items()) if solver in by]
        turn = next(((a, b) for (a, ya), (b, yb) in zip(pts, pts[1:]) if side_of_one(ya) * side_of_one(yb) < 0), None)
        if turn:
            turns[solver] = turn
    return turns


def turns_apart(one, other):
    """(least, most) distance between a turn inside the bracket ``one`` = (a, b) and one inside
    ``other``."""
    return max(0.0, one[0] - other[1], other[0] - one[1]), max(one[1] - other[0], other[1] - one[0])


def _enhancement_onset(by_travel):
    """Where each solver's normalized pull-off first crosses 1 (the travels either side), how
    far apart the two turns can be, and how far apart the two solvers are at the travels where
    both lie on the same side of 1."""
    turns = enhancement_turns(by_travel)
    if not turns:
        return ""
    text = [f"the {'FEM' if solver == 'fem' else 'lattice'}'s between travel {a:g} and {b:g}"
            for solver, (a, b) in turns.items()]
    same_side = []
    for by in by_travel.values():
        if "fem" in by and "lattice" in by:
            f, l = by["fem"]["normalized_pull_off"], by["lattice"]["normalized_pull_off"]
            if side_of_one(f) * side_of_one(l) > 0:
                same_side.append(abs(l / f - 1))
    apart = ""
    if len(turns) == 2:
        least, most = turns_apart(turns["fem"], turns["lattice"])
        apart = (f", so the two turns lie between {least:g} and {most:g} apart in travel (the lattice "
                 f"spacing is 1); a point between them is enhanced in one solver and weakened in the other")
    return (" The pull-off turns from weakened to enhanced (the cylinder presses into the next troughs) "
            + " and ".join(text) + apart + (f"; at the travels where both solvers are on the same side of 1 "
                                            f"they differ by at most {max(same_side):.1%}." if same_side else "."))


def _two_solver_sweep(key, title, points, failures, where, files):
    """The small cross-check scene over ``key``, both solvers: table and figure."""
    by_value = {}
    for solver, runs in points.items():
        for rec in runs:
            by_value.setdefault(rec["params"][key], {})[solver] = rec["result"]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for solver in points:
        xs = sorted(v for v in by_value if solver in by_value[v])
        ax.plot(xs, [by_value[v][solver]["normalized_pull_off"] for v in xs], "o-", label=solver)
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set_xlabel(key)
    ax.set_ylabel("normalized pull-off")
    ax.legend(fontsize=8)
    figure = f"pulloff-small-{key}.png"
    save(fig, where, figure)

    def cell(v, solver, k):
        r = by_value[v].get(solver)
        return f"{r[k]:.3f}" if r else "-"
    rows = [(v, *(cell(v, s, k) for k in ("pull_off_force", "flat_pull_off_force", "normalized_pull_off")
                  for s in ("lattice", "fem")),
             rel(by_value[v]["lattice"]["pull_off_force"], by_value[v]["fem"]["pull_off_force"])
             if len(by_value[v]) == 2 else "-") for v in sorted(by_value)]
    return (f"\nSmall cross-check scene {title} ({files}; each point "
            f"`{run_command('pulloff', {**SMALL, key: key[0].upper()})}`, the FEM's with "
            f"`{' '.join(f'--set {k}={v}' for k, v in CROSSCHECK_FEM.items())}`):\n\n"
            + table([key, "pull-off lattice", "FEM", "flat lattice", "FEM", "normalized lattice",
                     "FEM", "lattice vs FEM"], rows)
            + "".join(f"\n- stopped: {m}\n" for m in failures)
            + f"\n![normalized pull-off {title}, small cross-check scene]({figure})\n")


def _size(rec):
    s = rec["size"]
    if "atoms" in s:
        def count(v):        # per phase in the records of the core before fem_vs_lattice.paths
            return sum(v.values()) if isinstance(v, dict) else v
        evals = sum(count(s[k]["force_evaluations"]) for k in ("wrinkled", "flat") if k in s)
        return f"{s['atoms']} atoms, {evals} force evaluations"
    iters = sum(s[k]["newton_iterations"] for k in ("wrinkled", "flat") if k in s)
    return f"{s['dofs']} dofs, {iters} Newton iterations"


def wave_count(rec):
    """The wave count of a pull-off record's wrinkled cell: the FEM's seeded one, else the dominant
    one of the surface before indentation over the compressed period; 0 at strain 0."""
    p = rec["params"]
    if not p["strain"]:
        return 0
    seeded = rec["size"].get("wrinkled", {}).get("n_waves")
    if seeded:
        return int(seeded)
    s = rec["result"]["start_surface"]
    return dominant_wave_count(s["x"], s["y"], p["L"] * (1.0 - p["strain"]))


def jump_sequence(r):
    """The contact jumps of result ``r`` in order, as 'phase: before->after at depth, ...'."""
    phases = {}
    for j in contact_jumps(r):
        phases.setdefault(j["phase"], []).append(
            f"{j['n_contacts_before']}->{j['n_contacts_after']} at {j['depth']:.3f}")
    return "; ".join(f"{phase}: {', '.join(jumps)}" for phase, jumps in phases.items()) or "none"


def _matched_jumps(label, lat, fem):
    """The two solvers' contact jumps side by side: the k-th jump that raised the number of
    wrinkles in contact on approach (lowered it on retraction) of one solver against the other's
    k-th; only where both have the same count."""
    rows = []
    for phase, sign in (("approach", 1), ("retraction", -1)):
        a, b = ([j for j in r["force_jumps"] if j["phase"] == phase
                 and sign * (j["n_contacts_after"] - j["n_contacts_before"]) > 0] for r in (lat, fem))
        if a and len(a) == len(b):
            rows += [(phase, k + 1, f"{x['depth']:.3f}", f"{y['depth']:.3f}", f"{x['depth'] - y['depth']:+.3f}",
                      f"{x['size']:+.2f}", f"{y['size']:+.2f}") for k, (x, y) in enumerate(zip(a, b))]
    if not rows:
        return ""
    return (f"\nForce jumps in which a wrinkle came into or out of contact, {label}, matched in order "
            "(the target: at matching depths):\n\n"
            + table(["phase", "k-th", "lattice depth", "FEM depth", "lattice - FEM", "lattice size",
                     "FEM size"], rows))


def _curves(ax, label, r):
    for name, c in (("wrinkled", r["curve"]), ("flat", r["flat"]["curve"])):
        ax.plot(c["depth"], c["force"], ".-", ms=2, lw=0.8, label=f"{label}, {name}")


def _row(label, rec):
    r, p = rec["result"], rec["params"]
    return (label, f"{p['L']} x {p['H']}, h = {p['h']}", p["R"], p["eps"], p["strain"],
            f"{r['pull_off_force']:.3f}", f"{r['flat_pull_off_force']:.3f}",
            f"{r['normalized_pull_off']:.3f}", r["max_contacts"], len(contact_jumps(r)),
            _size(rec), f"{rec['wall_time_s']:.0f}")


HEADER = ["run", "L x H, film", "R", "eps", "strain", "pull-off", "flat pull-off", "normalized",
          "max contacts", "contact jumps", "size", "wall (s)"]


def _section(scenes, paper, sweeps, travel, where, commands):
    """``scenes``: {scene label: {solver: run record}} of the scenes both solvers ran; ``travel``:
    the travel study's data file, or None."""
    text = "## Adhesion of a wrinkled surface (pull-off)\n\n"
    records = {f"{s} ({label})": rec for label, by_solver in scenes.items() for s, rec in by_solver.items()}
    if not (records or paper or sweeps):
        return text + "No pull-off runs yet: " + "; ".join(f"`{c}`" for c in commands) + "\n"
    text += ("Each run: the bilayer compressed to `strain` (wrinkled) and the same bilayer at strain "
             "0 (flat), same solver and settings; indent, retract past pull-off. Pull-off: most "
             "tensile force on retraction; normalized = wrinkled / flat. Contact segments: surface "
             "runs with gap below the gap of most tensile traction (`fem_vs_lattice/physics/contact.py`). "
             "Wall times measured with other jobs sharing the two cores. Commands: "
             + "; ".join(f"`{c}`" for c in commands) + "\n\n")
    rows = [_row(label, rec) for label, rec in records.items()]
    rows += [_row(label, rec) for label, rec in paper.items()]
    text += table(HEADER, rows)
    for label, by_solver in scenes.items():
        if "lattice" in by_solver and "fem" in by_solver:
            lat, fem = by_solver["lattice"]["result"], by_solver["fem"]["result"]
            text += (f"\nLattice vs FEM, {label}: pull-off {rel(lat['pull_off_force'], fem['pull_off_force'])}, "
                     f"flat {rel(lat['flat_pull_off_force'], fem['flat_pull_off_force'])}, normalized "
                     f"{rel(lat['normalized_pull_off'], fem['normalized_pull_off'])} (target: 10 %).\n")
            text += _matched_jumps(label, lat, fem)
    panels = [(label, by_solver) for label, by_solver in scenes.items() if by_solver]
    panels += [("FEM at the paper's size", {label.split(" (")[0]: rec}) for label, rec in paper.items()]
    if panels:
        fig, axes = plt.subplots(1, len(panels), figsize=(1 + 5 * len(panels), 4), squeeze=False)
        for ax, (title, by_solver) in zip(axes[0], panels):
            for s, rec in by_solver.items():
                _curves(ax, s, rec["result"])
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("indenter depth (r0)")
            ax.set_ylabel("P (compressive > 0)")
            ax.legend(fontsize=7)
        save(fig, where, "pulloff-curves.png")
        text += "\n![force-depth, flat and wrinkled](pulloff-curves.png)\n"
    for label, rec in list(records.items()) + list(paper.items()):
        jumps = contact_jumps(rec["result"])
        if jumps:
            text += (f"\nContact jumps, {label} (x of the wrinkle relative to the indenter axis):\n\n"
                     + table(["phase", "depth before", "depth after", "size", "contacts before",
                              "after", "detached at x", "attached at x"],
                             [(j["phase"], f"{j['depth_before']:.3f}", f"{j['depth']:.3f}",
                               f"{j['size']:+.3f}", j["n_contacts_before"], j["n_contacts_after"],
                               fmt(j["detached_x"]), fmt(j["attached_x"])) for j in jumps]))
    for name, (key, reading, values, data) in sweeps.items():
        pts = sorted((r for r in data["points"] if "result" in r), key=lambda rec: rec["params"][key])
        xs = [rec["params"][key] for rec in pts]
        ys = [rec["result"]["normalized_pull_off"] for rec in pts]
        fig, ax = plt.subplots(figsize=(5, 3.5))
        other = next((c for n, *_, c in SWEEPS if n == name), None)
        if other in sweeps:
            o = sorted((r for r in sweeps[other][3]["points"] if "result" in r), key=lambda rec: rec["params"][key])
            ax.plot([r["params"][key] for r in o], [r["result"]["normalized_pull_off"] for r in o], "s--",
                    color="0.5", label="default protocol")
        ax.plot(xs, ys, "o-", label=_protocol_name(pts) + " protocol")
        ax.axhline(1.0, color="k", lw=0.5)
        ax.set_xlabel(key)
        ax.set_ylabel("normalized pull-off (FEM)")
        ax.legend(fontsize=8)
        save(fig, where, f"{name}.png")
        missing = [f"{key} = {v:g}" for v in values if v not in xs]
        missing += [f"{r['overrides']}: {r['error']}" for r in data["points"] if "error" in r]
        text += (f"\nDesign curve `reports/data/{name}.json` ({reading}; "
                 f"{data.get('command', 'fem-vs-lattice sweep')}):\n\n"
                 + table([key, "pull-off", "flat", "normalized", "max contacts", "contacts at pull-off",
                          "max contact half-width", "start gap", "deepest below crest",
                          "largest compressive force", "half-frequency ratio before indenting",
                          "paper's reading", "wall (s)"],
                         [(x, f"{rec['result']['pull_off_force']:.3f}",
                           f"{rec['result']['flat_pull_off_force']:.3f}", f"{y:.3f}",
                           rec["result"]["max_contacts"], len(rec["result"]["pull_off_contacts"]),
                           fmt(max_contact_half_width(rec["result"])), *_protocol_cells(rec),
                           f"{_start_doubling(rec):.3f}" if rec["params"]["strain"] > 0 else "-",
                           paper_pulloff_reading(key, x, y) or "-", _wall(rec))
                          for x, y, rec in zip(xs, ys, pts)])
                 + ("\nwall (s): the run's own time; a path marked cached was taken from the path "
                    "cache (computed by an earlier point or run with the same path parameters) and "
                    "its time is not in it.\n" if any(_cached_paths(rec) for rec in pts) else "")
                 + ("\nA path marked resumed was interrupted and resumed from its checkpoint: its "
                    "time up to that checkpoint is added to the run's own (the work between the "
                    "checkpoint and the interruption was done twice and is counted once).\n"
                    if any(_time_before_resume(rec) for rec in pts) else "")
                 + (f"\nMax contact half-width: half the largest span of the contact segments "
                    f"along the path (travel {pts[0]['params']['max_depth']:g}). The paper reports a "
                    f"maximum contact radius around {PAPER['pulloff_max_contact_radius']:g} for its "
                    "Sec. 5.1 scene (h = 2, strain 0.15), more than twice these runs'. If its Sec. "
                    "5.2-5.3 runs indented as deep, they pressed more wrinkles into contact than "
                    "these; where the paper's reading is not reproduced, that difference of "
                    f"protocol is the first candidate ({_travel_status(travel)}).\n"
                    if pts and _protocol_name(pts) == "default" else "")
                 + ("\nThe published protocol (`--set protocol=published`): the published input's "
                    "start gap above the highest crest (6 + 102 above the flat surface less the "
                    "crest's rise at strain 0.1, the same gap for every strain), inside the "
                    "adhesion's reach, so the path approaches it from rc above the crest; then 15 "
                    "down and 27.5 up, as the published input moves the indenter.\n"
                    if pts and _protocol_name(pts) == "published" else "")
                 + code_versions(pts) + _crossover(key, xs, ys) + _doubling(key, pts)
                 + (f"\nNot in this file yet: {'; '.join(missing)}.\n" if missing else "")
                 + (f"\nHow this file was made: {data['assembled']}\n" if data.get("assembled") else "")
                 + f"\n![{key} sweep]({name}.png)\n")
    return text


def _protocol_name(points):
    return protocol_of(points[0]["params"]) if points else "default"


def _protocol_cells(rec):
    """Start gap above the highest crest, deepest point below it and largest compressive force
    of the record's wrinkled path (records from before the protocol was stated: from the
    parameters, the force "-")."""
    stated = rec["result"].get("protocol")
    deepest = f"{preload_map.deepest_below_crest(rec):.2f}"
    if stated:
        return f"{stated['start_gap']:.2f}", deepest, f"{stated['largest_compressive_force']:.3f}"
    return f"{rec['params']['initial_gap']:.2f}", deepest, "-"


def _cached_paths(rec):
    """Names of the record's paths taken from the path cache (older records do not say)."""
    return path_reuse(rec["size"]).get("cached_paths", [])


def _time_before_resume(rec):
    """Per computed path resumed from its checkpoint: the path's time up to the last checkpoint
    (its runs before this one), which the record's own wall time does not hold."""
    return path_reuse(rec["size"]).get("resumed_paths", {})


def _wall(rec):
    cached, before = _cached_paths(rec), _time_before_resume(rec)
    notes = [f"{name} resumed, {seconds:,.0f} s before" for name, seconds in before.items()]
    notes += [f"{', '.join(cached)} cached"] if cached else []
    return f"{rec['wall_time_s'] + sum(before.values()):.0f}" + (f" ({'; '.join(notes)})" if notes else "")


def _start_doubling(rec):
    """Half-frequency ratio (:func:`period_doubling_ratio`) of the wrinkled surface before
    indentation, for its dominant wave count, over the compressed cell's period; the record
    holds the surface nodes' current x, not their reference x (paper-size cell at strain 0.2:
    0.374 here, 0.580 over the reference x of the cached cell)."""
    s, p = rec["result"]["start_surface"], rec["params"]
    period = p["L"] * (1.0 - p["strain"])
    return period_doubling_ratio(s["x"], s["y"], period, dominant_wave_count(s["x"], s["y"], period))


def doubling_reading(pts):
    """The paper's reading of period doubling on the strain curve ``pts`` (run records): the first
    doubled cell against the last sinusoidal one, as (what the curve shows, holds), or None when
    no cell or every cell of the curve is doubled."""
    rows = [(rec["params"]["strain"], _start_doubling(rec), rec["result"]["normalized_pull_off"])
            for rec in pts if rec["params"]["strain"] > 0]
    doubled = [r for r in rows if r[1] >= PERIOD_DOUBLING_RATIO]
    sinusoidal = [r for r in rows if r[1] < PERIOD_DOUBLING_RATIO and (not doubled or r[0] < doubled[0][0])]
    if not doubled or not sinusoidal:
        return None
    (e_d, r_d, n_d), (e_s, r_s, n_s) = doubled[0], sinusoidal[-1]
    return (f"the first doubled cell (half-frequency ratio >= {PERIOD_DOUBLING_RATIO:g}) is at "
            f"strain {e_d:g} (ratio {r_d:.3f}); its normalized pull-off {n_d:.3f} against {n_s:.3f} at "
            f"strain {e_s:g}, the last sinusoidal one (ratio {r_s:.4f}): a change of {n_d - n_s:+.3f}, "
            f"read as little within {PAPER_DOUBLING_CHANGE:g}", abs(n_d - n_s) <= PAPER_DOUBLING_CHANGE)


def _doubling(key, pts):
    if key != "strain":
        return ""
    claim = ("\nPeriod doubling (paper: at 20 % strain it changes the adhesion little against the "
             "sinusoidal wrinkles; half-frequency ratio of the surface before indenting, over its "
             "nodes' current x)")
    reading = doubling_reading(pts)
    if reading is None:
        doubled = any(_start_doubling(r) >= PERIOD_DOUBLING_RATIO for r in pts if r["params"]["strain"] > 0)
        return f"{claim}: not tested, {'every' if doubled else 'no'} cell of this curve is doubled.\n"
    shown, holds = reading
    return f"{claim}: {shown}: {'agrees' if holds else 'DISAGREES'}.\n"


def _crossover(key, xs, ys):
    if key != "eps" or len(xs) < 2:
        return ""
    shown, holds = paper_crossover_reading(xs, ys)
    return f"\nCrossover: {shown}: {'-' if holds is None else 'agrees' if holds else 'DISAGREES'}.\n"


def sec51_reading(r):
    """The paper's four statements on its Sec. 5.1 run (h = 2, eps = 0.5, strain 0.15), each as
    (statement, what result ``r`` shows, holds: True / False)."""
    retraction = [j for j in contact_jumps(r) if j["phase"] == "retraction"]
    one_by_one = [j for j in retraction if j["n_contacts_before"] - j["n_contacts_after"] == 1]
    approach = [-j["size"] for j in r["force_jumps"] if j["phase"] == "approach"]
    flat_approach = [-j["size"] for j in r["flat"]["force_jumps"] if j["phase"] == "approach"]
    # smooth: no jump of the flat curve but the contact's first snap and its pull-off
    flat_inner = [j for j in r["flat"]["force_jumps"]
                  if not (j["phase"] == "approach" and j["n_contacts_before"] == 0)
                  and not (j["phase"] == "retraction" and j["n_contacts_after"] == 0)]
    pull_in, flat_pull_in = max(approach, default=0.0), max(flat_approach, default=0.0)
    width = max_contact_half_width(r)
    sizes = ", ".join(f"{j['size']:+.2f}" for j in retraction[:12])
    return [("individual wrinkles detach one by one; the force jumps",
             f"{len(retraction)} detachment jumps on retraction, {len(one_by_one)} of them one "
             f"wrinkle at a time (sizes {sizes}{', ...' if len(retraction) > 12 else ''})",
             len(retraction) >= 2 and len(one_by_one) >= 0.5 * len(retraction)),
            ("pull-in is largely suppressed",
             f"largest tensile jump on approach {pull_in:.3g}, flat bilayer's {flat_pull_in:.3g}",
             pull_in < 0.5 * flat_pull_in),
            ("the flat surface's curve is smooth",
             f"{len(flat_inner)} flat-curve jumps besides its first contact and its pull-off",
             not flat_inner),
            (f"max contact radius about {PAPER['pulloff_max_contact_radius']:g}",
             f"max contact half-width {fmt(width)} (deepest indentation {max(r['curve']['depth']):.3g})",
             width is not None and abs(width / PAPER["pulloff_max_contact_radius"] - 1) <= 0.25)]


def _sec51(paper):
    text = ""
    for label, rec in paper.items():
        if "5.1" not in label:
            continue
        name = next(n for lab, n in PAPER_POINTS if lab == label)
        rows = [(claim, shown, "agrees" if holds else "DISAGREES") for claim, shown, holds in sec51_reading(rec["result"])]
        overrides = {k: rec["params"][k] for k in ("h", "eps", "strain")}
        published = rec["params"].get("protocol") == "published"
        if published:
            overrides["protocol"] = "published"
        text += (f"\n### The paper's Sec. 5.1 run, {'the published protocol' if published else 'the default travel'} "
                 f"(FEM, `reports/data/{name}.json`)\n\n"
                 f"{run_command('pulloff', overrides, 'fem')}. "
                 "Pull-in suppressed: the largest approach jump under half the flat bilayer's; one by one: "
                 "at least two detachment jumps, at least half of them of one wrinkle; contact radius: "
                 "within 25 % of the paper's.\n\n"
                 + table(["paper (Sec. 5.1)", "this run", "reading"], rows)
                 + (f"\nHow this run was made: {rec['assembled']}\n" if rec.get("assembled") else ""))
    return text


#: the issue's budget for one paper-size FEM point: compress, indent, retract (issue #6)
POINT_BUDGET_S = 15 * 60


def _point_cost(sweeps):
    """The committed timing run of the scene's default point (a run record), against the budget
    and against the design curve's point of the same parameters."""
    rec = load_record("pulloff-fem-point-cost")
    if not rec:
        return ""
    p, r, s = rec["params"], rec["result"], rec["size"]
    wrinkled, flat = s["wrinkled"], s["flat"]
    same = _sweep_point(sweeps, "pulloff-strain-sweep-fem", **p)
    return ("\n### Cost of one paper-size point (`reports/data/pulloff-fem-point-cost.json`)\n\n"
            f"The scene's default point (h = {p['h']:g}, strain {p['strain']:g}, eps {p['eps']:g}, "
            f"travel {p['max_depth']:g}, {s['dofs']:,} unknowns), compression and both paths computed: "
            f"**{rec['wall_time_s']:.0f} s**, "
            + ("within" if rec["wall_time_s"] <= POINT_BUDGET_S else "over")
            + f" the budget of {POINT_BUDGET_S / 60:g} minutes. Wrinkled path with its compression "
            f"{wrinkled['wall_time_s']:.0f} s ({wrinkled['accepted_steps']} accepted and "
            f"{wrinkled['rejected_steps']} rejected depth steps, {wrinkled['newton_iterations']} Newton "
            f"iterations in the accepted ones, {wrinkled['compression_newton_iterations']} in the "
            f"compression); flat path {flat['wall_time_s']:.0f} s ({flat['accepted_steps']} / "
            f"{flat['rejected_steps']} steps, {flat['newton_iterations']} iterations). Pull-off "
            f"{r['pull_off_force']:.3f}, normalized {r['normalized_pull_off']:.4f}"
            + (f"; the design curve's point of these parameters (code version "
               f"`{same.get('code_version') or 'not recorded'}`), {same['result']['normalized_pull_off']:.4f} ({rel(r['normalized_pull_off'], same['result']['normalized_pull_off'])}) "
               f"(its wrinkled path took {same['size']['wrinkled']['wall_time_s']:.0f} s)" if same else "")
            + f". How it was run: {rec['assembled']}.\n")


def _sweep_point(sweeps, name, **params):
    """The run record of design-curve file ``name`` with these parameter values, or None."""
    points = sweeps[name][3]["points"] if name in sweeps else []
    return next((r for r in points if "result" in r
                 and all(r["params"][k] == v for k, v in params.items())), None)


def _paper_curves(sweeps, where):
    """Force-depth curves at the paper's size from the design-curve files: the Fig. 5b analog
    (strain 0.05 and 0.1 at eps 0.1, with the flat bilayer) and the Fig. 6b-c analogs (eps 0.25
    and 1.0 at strain 0.1)."""
    panels = [("Fig. 5b analog: eps 0.1", [(f"strain {e:g}", _sweep_point(sweeps, "pulloff-strain-sweep-fem", strain=e))
                                           for e in (0.05, 0.1)]),
              ("Fig. 6b analog: strain 0.1, eps 0.25", [("", _sweep_point(sweeps, "pulloff-eps-sweep-fem", eps=0.25))]),
              ("Fig. 6c analog: strain 0.1, eps 1.0", [("", _sweep_point(sweeps, "pulloff-eps-sweep-fem", eps=1.0))])]
    panels = [(title, [(label, rec) for label, rec in runs if rec]) for title, runs in panels]
    panels = [(title, runs) for title, runs in panels if runs]
    if not panels:
        return ""
    fig, axes = plt.subplots(1, len(panels), figsize=(1 + 5 * len(panels), 4), squeeze=False)
    for ax, (title, runs) in zip(axes[0], panels):
        for k, (label, rec) in enumerate(runs):
            c = rec["result"]["curve"]
            ax.plot(c["depth"], c["force"], ".-", ms=2, lw=0.8, label=f"wrinkled {label}".strip())
            if k == len(runs) - 1:        # one flat reference per panel (the same for every strain)
                f = rec["result"]["flat"]["curve"]
                ax.plot(f["depth"], f["force"], ".-", ms=2, lw=0.8, color="k", label="flat")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("indenter depth (r0)")
        ax.set_ylabel("P (compressive > 0)")
        ax.legend(fontsize=7)
    save(fig, where, "pulloff-paper-curves.png")
    return ("\n### Force-depth at the paper's size (FEM)\n\nFrom the design-curve files above "
            "(h = 4, R = 2000, L = 2022, H = 1000); depth 0 is 6 above the highest crest.\n\n"
            "![force-depth at the paper's size](pulloff-paper-curves.png)\n")


def _mesh_check(sweeps):
    """The committed 32-mesh runs (``reports/data/pulloff-paper-mesh.json``) against the design
    curves' points of the same strain and eps, which are the 16 mesh (the scene's default)."""
    data = load_record("pulloff-paper-mesh")
    pairs = [(r, _design_point(sweeps, r["strain"], r["eps"])) for r in (data or {}).get("rows", [])]
    pairs = [(r["cells_per_wavelength_32"], r["strain"], r["eps"], rec) for r, rec in pairs if rec]
    if not pairs:
        return ""
    rows = [(strain, eps, *(f"{rec['result'][k]:.4f} ({rel(rec['result'][k], a[k])})" for k in
                            ("pull_off_force", "flat_pull_off_force", "normalized_pull_off")),
             f"{a['contact_jumps']} / {len(contact_jumps(rec['result']))}", f"{a['wall_time_s']:.0f} / {_wall(rec)}")
            for a, strain, eps, rec in pairs]
    worst = max(abs(rec["result"]["normalized_pull_off"] / a["normalized_pull_off"] - 1) for a, _, _, rec in pairs)
    versions = sorted({rec.get("code_version") or "not recorded" for *_, rec in pairs})
    return ("\n### Mesh check at the paper's size (`reports/data/pulloff-paper-mesh.json`)\n\n"
            f"{data['what']}. 16-mesh value (its difference from the 32 mesh); 32 mesh: "
            f"{data['command_32']}; 16 mesh: the design curves' points of the same strain and eps "
            f"(FEM code version {', '.join(f'`{v}`' for v in versions)}; their files' commands and "
            f"wall-time notes above). Largest difference of the normalized pull-off: {worst:.2%}. Wall "
            "times with other jobs sharing the two cores (the 32-mesh points ran two at a time, some "
            "with their flat path from the cache).\n\n"
            + table(["strain", "eps", "pull-off", "flat", "normalized", "contact jumps 32 / 16",
                     "wall (s) 32 / 16"], rows))


def _design_point(sweeps, strain, eps):
    """The design curves' run record of this strain and eps (either file), or None."""
    return next((rec for name in sweeps if (rec := _sweep_point(sweeps, name, strain=strain, eps=eps))), None)


def _travel_status(data):
    """One clause on the travel study (its data file ``data``, or None): where it is, and what it
    found if it ran."""
    if not data or not data["travels"]:
        return ("the study that tests it at 5 % strain, `python -m fem_vs_lattice.studies.benchmarks."
                "pulloff_travel`, has not been run to the end yet")
    deepest = max(t["travel"] for t in data["travels"])
    found = [f"strain {t['strain']:g}: {paper_pulloff_reading('strain', t['strain'], t['normalized_pull_off']) or fmt(t['normalized_pull_off'])}"
             for t in data["travels"] if t["travel"] == deepest]
    return (f"tested in the travel study below: at travel {deepest:g} the paper's readings are, "
            + "; ".join(found))


def _travel(data, sweeps):
    if not data:
        return ""
    rows = [(t["strain"], t["travel"], f"{t['pull_off_force']:.4f}", f"{t['flat_pull_off_force']:.4f}",
             f"{t['normalized_pull_off']:.4f}",
             paper_pulloff_reading("strain", t["strain"], t["normalized_pull_off"]) or "-",
             t["max_contacts"], fmt(t["max_contact_half_width"]), fmt(t["flat_max_contact_half_width"]),
             f"{t['max_compressive_force']:.1f}", t["contact_jumps"],
             f"{t['newton_iterations']['wrinkled']} / {t['newton_iterations']['flat']}",
             f"{t['wall_time_s']:.0f}") for t in data["travels"]]
    flats = [t["flat_pull_off_force"] for t in data["travels"]]
    spread = (max(flats) - min(flats)) / max(flats)
    text = (f"\nFlat pull-off over every case: {min(flats):.4f} to {max(flats):.4f} ("
            + ("within 0.1 %: it does not depend on how deep the cylinder went" if spread < 1e-3 else
               f"a spread of {spread:.1%} with the travel")
            + "); the wrinkled one, normalized, by strain and travel: "
            + "; ".join(f"strain {e:g}: " + ", ".join(f"{t['normalized_pull_off']:.3f} at travel {t['travel']:g}"
                                                      for t in data["travels"] if t["strain"] == e)
                        for e in sorted({t["strain"] for t in data["travels"]})) + ".")
    for t in data["travels"]:      # the coarser steps against the design curve's default ones
        point = _sweep_point(sweeps, "pulloff-strain-sweep-fem", strain=t["strain"], max_depth=t["travel"])
        if point:
            v = point["result"]["normalized_pull_off"]
            text += (f" Steps: at strain {t['strain']:g}, travel {t['travel']:g} these steps give "
                     f"{t['normalized_pull_off']:.4f}, the design curve's default steps {v:.4f} "
                     f"({rel(t['normalized_pull_off'], v)}).")
    return ("\n### Travel study: how deep the cylinder went (`reports/data/pulloff-paper-travel.json`)\n\n"
            "Does the paper-size pull-off depend on the travel? Scene defaults at each strain and travel, "
            f"depth steps {data['depth_steps']} for every path (`{data['command']}`"
            + (f"; {data['assembled']}" if data.get("assembled") else "") + "). Wall times with other "
            "jobs sharing the two cores.\n\n"
            + table(["strain", "travel", "pull-off", "flat", "normalized", "paper's reading", "max contacts",
                     "max contact half-width", "flat's", "deepest compressive force", "contact jumps",
                     "Newton iterations wrinkled / flat", "wall (s)"], rows) + text + "\n")


def _snapshots(where):
    data = load_record("pulloff-snapshots")
    if not data:
        return ""
    states = data["states"]
    values = np.concatenate([e["sigma_yy"] for e in states.values()])
    lim = float(np.percentile(np.abs(values), 99))
    fig, axes = plt.subplots(2, 2, figsize=(12, 5.5), sharex=True, sharey=True)
    top = max(max(max(e["y"]), e["indenter_center_y"] - data[f"{k.split('/')[0]}_params"]["R"])
              for k, e in states.items()) + 1.0
    for i, name in enumerate(("wrinkled", "flat")):
        for j, solver in enumerate(("lattice", "fem")):
            e, ax, p = states[f"{solver}/{name}"], axes[i, j], data[f"{solver}_params"]
            sc = ax.scatter(e["x"], e["y"], c=e["sigma_yy"], s=5 if solver == "lattice" else 3,
                            cmap="RdBu_r", vmin=-lim, vmax=lim)
            # the indenter's arc, where it exists over the shown part of the cell (R may be smaller)
            x = np.linspace(max(min(e["x"]), -p["R"]), min(max(e["x"]), p["R"]), 300)
            ax.plot(x, e["indenter_center_y"] - np.sqrt(p["R"] ** 2 - x * x), "k-", lw=0.6)
            ax.set_title(f"{solver}, {name}: pull-off {e['pull_off_force']:.3f} at depth "
                         f"{e['pull_off_depth']:.3f}", fontsize=9)
            ax.set_aspect("equal")
            ax.set_ylim(-data["depth_shown"], top)
    for ax in axes[-1]:
        ax.set_xlabel("x - indenter axis")
    for ax in axes[:, 0]:
        ax.set_ylabel("y - H")
    fig.tight_layout(rect=(0, 0, 0.92, 1))
    fig.colorbar(sc, cax=fig.add_axes((0.93, 0.15, 0.015, 0.7)), label="sigma_yy")
    write_figure(fig, os.path.join(where, "pulloff-snapshots.png"))
    plt.close(fig)
    p = data["lattice_params"]
    same = [(k, e["pull_off_force"], e["committed_pull_off_force"]) for k, e in states.items()]
    return (f"\n### sigma_yy at pull-off (paper Fig. 5c, 6e-f analogs; small cross-check scene, "
            f"{p['L']} x {p['H']}, h = {p['h']}, R = {p['R']:g}, eps = {p['eps']:g}, strain "
            f"{p['strain']:g})\n\n"
            "The most tensile state on retraction of the wrinkled and the flat path. Lattice: "
            "LAMMPS `compute stress/atom` over the atom's reference area; FEM: element-averaged "
            "Cauchy sigma_yy at the deformed centroids. Tension positive, in the units of G; the "
            "line is the indenter. "
            + "Largest tension shown: " + "; ".join(f"{k} {max(e['sigma_yy']):.2f}" for k, e in states.items())
            + ". The lattice's largest tension is "
            + " and ".join(f"{max(states['lattice/' + n]['sigma_yy']) / max(states['fem/' + n]['sigma_yy']):.1f}x"
                           f" the FEM's ({n})" for n in ("wrinkled", "flat"))
            + ", at the top row. Two "
            "reasons, not separated here: LAMMPS gives each surface atom half of every L-J pair's "
            "r_ij f_ij, whose lever arm is the gap (about 1.7) and not a length inside the solid, "
            "over the atom's reference area (1/2 on the top row); and the FEM's value is an average "
            "over a surface element, one film layer thick. Below the top row the two fields have "
            "the same sign pattern: tension under the crest in contact, compression along the "
            "flanks, where sigma_yy picks up the film's compressive stress along the sloping "
            "surface. The runs that wrote these states (LAMMPS dumps and VTU in "
            f"artefacts/pulloff-snapshots/, `{SNAPSHOTS}`, data `reports/data/pulloff-snapshots.json`) "
            "reproduce the committed small cross-check: "
            + "; ".join(f"{k} pull-off {a:.4f} (committed {b:.4f})" for k, a, b in same)
            + ".\n\n![sigma_yy at pull-off](pulloff-snapshots.png)\n")
