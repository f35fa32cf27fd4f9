"""Report section: the preload map at the paper's size (FEM, paper Sec. 5.2-5.3): the normalized
pull-off against the compressive strain and the preload, at eps 0.1 and 0.5, with the boundary
between enhanced and weakened adhesion, and where the paper's readings sit on it.

The preload is the force at the deepest point, compressive positive (`preload`). Each (eps, strain)
is indented to several depths: the default protocol at several travels from 6 above the highest
crest, and the published protocol (15 down from the published start gap). The boundary at one
strain is where the normalized pull-off crosses 1 between two neighbouring preloads, linear in
the preload between them (`crossings`)."""
from __future__ import annotations

import numpy as np

from fem_vs_lattice.report.summary import paper_pulloff_reading
from fem_vs_lattice.physics.contact import still_attached
from fem_vs_lattice.report.tools import code_versions, load_record, plt, save, side_of_one, table
from fem_vs_lattice.scenes.registry import get_scene

#: the map's cell: the paper's Sec. 5.2-5.3 cell; every other parameter at the scene's default
CELL = {"h": 4, "L": 2022, "H": 1000, "R": 2000.0, "sigma": 1.5, "rc": 6.0, "Gs": 2.0, "Gf": 200.0}
EPS = (0.1, 0.5)
STRAINS = (0.0, 0.025, 0.05, 0.075, 0.1, 0.15)
#: the map's own sweeps, the later cores' first (a point run again where an earlier core stopped),
#: then the design curves that hold points of the map's cell; a point found in more than one
#: file is taken from the first
FILES = ("pulloff-preload-fem-eps0.5-shallow-strain0.1-0.15",
         "pulloff-preload-fem-eps0.1-published-strain0.025", "pulloff-preload-fem-eps0.5-travel6.5",
         "pulloff-preload-fem-eps0.5-travel9", "pulloff-preload-fem-eps0.5-default",
         "pulloff-preload-fem-eps0.5-published", "pulloff-preload-fem-eps0.1-shallow-strain0.1-0.15",
         "pulloff-preload-fem-eps0.1-published-strain0.075",
         "pulloff-preload-fem-eps0.5-published-strain0.075", "pulloff-preload-fem-eps0.5-published-strain0.15",
         "pulloff-preload-fem-eps0.1-retry", "pulloff-preload-fem-eps0.5-retry",
         "pulloff-preload-fem-eps0.1-shallow", "pulloff-preload-fem-eps0.1-published",
         "pulloff-preload-fem-eps0.5-shallow",
         "pulloff-strain-sweep-fem", "pulloff-strain-sweep-fem-published",
         "pulloff-eps-sweep-fem", "pulloff-eps-sweep-fem-published")
#: the paper's readings on the map: (eps, strain) -> (key, value) of `paper_pulloff_reading`
READINGS = {(0.1, 0.05): ("strain", 0.05), (0.1, 0.1): ("strain", 0.1), (0.1, 0.15): ("strain", 0.15),
            (0.5, 0.1): ("eps", 0.5)}


def preload(result):
    """The force at the deepest point of the wrinkled path, where the indenter turns back
    (compressive positive): the preload of an adhesion test, the largest compressive force of
    the approach where the contact is compressed, and negative where it stayed tensile
    throughout (strong adhesion, a shallow indentation), which keeps such depths apart on the
    map's axis where the largest force of the path (its start's 0) would not."""
    c = result["curve"]
    deepest = max(i for i, phase in enumerate(c["phase"]) if phase == "approach")
    return c["force"][deepest]


def deepest_below_crest(rec):
    """The deepest point below the highest crest: stated by the record, else the travel less
    the start gap (records from before the protocol was stated)."""
    stated = rec["result"].get("protocol")
    if stated:
        return stated["deepest_below_crest"]
    return rec["params"]["max_depth"] - rec["params"]["initial_gap"]


def path_seconds(rec):
    """The wall time of the point's wrinkled path (the flat cell's: its flat path), the part
    resumed from a checkpoint included (the record's own wall time counts from the resume; the
    flat path is shared by the strains of one eps and indentation)."""
    size = rec.get("size", {})
    path = size.get("wrinkled") or size.get("flat") or {}
    return path.get("wall_time_s", rec["wall_time_s"])


def _level(rec):
    return _key(rec["params"])[2]


def _key(params):
    level = "published" if params.get("protocol") == "published" else f"travel {params['max_depth']:g}"
    return params["eps"], params["strain"], level


def _on_map(params):
    return (all(params.get(k) == v for k, v in CELL.items()) and params["eps"] in EPS
            and params["strain"] in STRAINS)


def map_points(files=FILES):
    """{(eps, strain): [(preload, normalized, record, file), ...] sorted by preload} of the map's
    cell, and the failures [(file, overrides, error)] of points no file holds, each once."""
    seen, points, failed = set(), {}, []
    for name in files:
        data = load_record(name)
        if not data:
            continue
        for rec in data["points"]:
            if "error" in rec:
                failed.append((name, rec["overrides"], rec["error"]))
                continue
            p = rec["params"]
            if not _on_map(p):
                continue
            if _key(p) in seen:
                continue
            r = rec["result"]
            # a record from before the scene refused a path that ended attached: refused here
            attached = [(n, still_attached(m)) for n, m in (("wrinkled", r), ("flat", r.get("flat"))) if m]
            refused = next((f"the {n} path's {a}" for n, a in attached if a), None)
            if refused:
                failed.append((name, rec["overrides"], f"NoResult: {refused} (read off the record)"))
                continue
            seen.add(_key(p))
            points.setdefault((p["eps"], p["strain"]), []).append((preload(r), r["normalized_pull_off"], rec, name))
    # a point that stopped is listed once, from the first file that holds it (the later core's)
    scene = get_scene("pulloff")
    failures, listed = [], set(seen)
    for n, o, e in failed:
        params = scene.resolve("fem", o)
        key = _key(params)
        if _on_map(params) and key not in listed:
            listed.add(key)
            failures.append((n, o, e))
    return {k: sorted(v, key=lambda t: t[0]) for k, v in points.items()}, failures


def crossings(levels):
    """Preloads at which the normalized pull-off of ``levels`` [(preload, normalized), ...]
    (sorted by preload) crosses 1, each as (preload, "enhanced" or "weakened" above it): linear
    in the preload between the two neighbours on either side."""
    out = []
    for (pa, ya), (pb, yb) in zip(levels, levels[1:]):
        if side_of_one(ya) * side_of_one(yb) < 0:
            out.append((pa + (1.0 - ya) * (pb - pa) / (yb - ya), "enhanced" if yb > 1 else "weakened"))
    return out


def boundary_text(levels):
    """How the side of 1 changes along the preload at one strain, in words."""
    found = crossings(levels)
    if found:
        return "; ".join(f"{side} above a preload of {p:.1f}" for p, side in found)
    side = side_of_one(levels[0][1])
    word = {1: "enhanced", -1: "weakened", 0: "exactly 1"}[side]
    return f"{word} at every preload ({levels[0][0]:.1f} to {levels[-1][0]:.1f})"


def section(where):
    points, failures = map_points()
    if not points:
        return ""
    fig, axes = plt.subplots(1, len(EPS), figsize=(5 * len(EPS), 3.8), squeeze=False)
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(STRAINS)))
    rows, boundary, readings = [], [], []
    for ax, eps in zip(axes[0], EPS):
        for colour, strain in zip(colours, STRAINS):
            pts = points.get((eps, strain))
            if not pts:
                continue
            if strain > 0:     # the flat cell: 1 by definition
                ax.plot([t[0] for t in pts], [t[1] for t in pts], "o-", color=colour, ms=4, label=f"strain {strain:g}")
                pub = [t for t in pts if _level(t[2]) == "published"]
                ax.plot([t[0] for t in pub], [t[1] for t in pub], "*", color=colour, ms=12, mec="k", mew=0.5)
                boundary.append((f"{eps:g}", f"{strain:g}", boundary_text([t[:2] for t in pts])))
            for pre, norm, rec, name in pts:
                r = rec["result"]
                rows.append((f"{eps:g}", f"{strain:g}", _level(rec), f"{deepest_below_crest(rec):.2f}", f"{pre:.2f}",
                             f"{r['pull_off_force']:.3f}", f"{r['flat_pull_off_force']:.3f}",
                             f"{norm:.3f}", {1: "enhanced", -1: "weakened", 0: "1"}[side_of_one(norm)],
                             r["max_contacts"], f"{path_seconds(rec):.0f}", f"`{name}`"))
            if (eps, strain) in READINGS:
                key, value = READINGS[(eps, strain)]
                for pre, norm, rec, _ in pts:
                    readings.append((f"{eps:g}", f"{strain:g}", _level(rec), f"{pre:.1f}",
                                     paper_pulloff_reading(key, value, norm)))
        for p, _ in [c for strain in STRAINS for c in crossings([t[:2] for t in points.get((eps, strain), [])])]:
            ax.axvline(p, color="0.7", lw=0.5, ls=":")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_title(f"eps = {eps:g} (paper's cell, FEM; star: published protocol)", fontsize=9)
        ax.set_xlabel("preload: force at the deepest point, compressive > 0 (e/r0)")
        ax.set_ylabel("normalized pull-off")
        ax.legend(fontsize=7)
    save(fig, where, "pulloff-preload-map.png")
    gaps = [f"eps {e:g}, strain {s:g}" for e in EPS for s in STRAINS if len(points.get((e, s), [])) < 4]
    files = ", ".join(f"`reports/data/{n}.json`" for n in FILES if load_record(n))
    return ("\n### Preload map at the paper's size (FEM): enhanced or weakened\n\n"
            "The normalized pull-off against the preload (the force at the deepest point, where the "
            "indenter turns back: compressive positive, negative where the contact stayed tensile "
            "throughout) on the paper's cell (2022 x 1000, h = 4, R = 2000), at eps 0.1 and 0.5. "
            "Each strain is indented to several depths: the default protocol at travels from 6 "
            "above the highest crest (`--set max_depth=T`) and the published protocol "
            "(`--set protocol=published`, the star). Above 1 the wrinkles enhance the adhesion, "
            "below 1 they weaken it; the boundary at one strain is where the curve crosses 1, "
            f"linear in the preload between its neighbours. Files: {files}; commands in each file. "
            "The cost column is the wrinkled path's wall time (the part before a resume from a "
            "checkpoint included), with one to three other runs on the two cores.\n\n"
            + table(["eps", "strain", "boundary along the preload"], boundary)
            + "\nThe paper's readings (Sec. 5.2 at eps 0.1, Sec. 5.3 at strain 0.1; its protocol is "
              "the published one) at each preload of the map:\n\n"
            + table(["eps", "strain", "indentation", "preload", "paper's reading"], readings)
            + "\nEvery point of the map:\n\n"
            + table(["eps", "strain", "indentation", "deepest below crest", "preload", "pull-off", "flat pull-off",
                     "normalized",
                     "side", "max contacts", "wrinkled path (s)", "file"], rows)
            + code_versions([rec for pts in points.values() for _, _, rec, _ in pts])
            + (f"\nFewer than four preloads so far: {'; '.join(gaps)}.\n" if gaps else "")
            + "".join(f"\n- stopped: `{n}` at {o}: {e}\n" for n, o, e in failures)
            + "\n![normalized pull-off against preload at the paper's size](pulloff-preload-map.png)\n")
