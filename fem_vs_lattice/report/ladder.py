"""Report section: error against run time (`fem_vs_lattice.studies.ladder`).

Both the full and the quick report read the committed reports/data/ladder-<scene>.json (the
ladder costs tens of CPU-minutes, too much for the quick report); `python -m
fem_vs_lattice.studies.ladder` regenerates them (resumable through the cache).
"""
from __future__ import annotations

from fem_vs_lattice.studies.ladder import COMMAND, THRESHOLDS
from fem_vs_lattice.report.tools import load_record, plt, save, table

SCENES = (("wrinkle", "Wrinkle onset strain (paper parameters, Gf/Gs = 100)"),
          ("jkr", "JKR pull-off force (R = 50, 100 x 50 block, eps = 0.5)"),
          ("pulloff", "Pull-off force of a wrinkled surface (small cross-check scene: 84 x 20, "
                      "h = 2, R = 30, eps = 0.5, strain 0.08)"))
#: one series per solver, the FEM's split by element order (the ladder's P1 rungs)
MARKERS = {"fem P2": ("o", "tab:blue"), "fem P1": ("^", "tab:cyan"), "lattice": ("s", "tab:red")}
#: errors below this are drawn at it
FLOOR = 1e-5


def _size(p):
    s = p.get("size", {})
    return f"{s['atoms']} atoms" if "atoms" in s else (f"{s['dofs']} dofs" if "dofs" in s else "-")


def _series(p):
    if p["solver"] != "fem":
        return p["solver"]
    return f"fem P{p['knobs'].get('degree', 2)}"


def _pct(v):
    return "-" if v is None else f"{v:.2%}"


def _references(data):
    """(name, figure title, error key, cheapest-run key) of each reference the scene has: its
    closed form, if any, and the converged FEM."""
    cf = data["closed_form"]
    return (((cf["name"], f"{cf['name']} ({cf['value']:.4g})", "error_closed_form",
              "cheapest_closed_form"),) if cf else ()) + (
        ("converged FEM", "converged FEM (same domain)", "error_fem", "cheapest_fem"),)


def _figure(data, where, name):
    refs = _references(data)
    fig, axes = plt.subplots(1, len(refs), figsize=(1 + 5 * len(refs), 4), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, (_, title, key, _) in zip(axes, refs):
        for series, (marker, color) in MARKERS.items():
            # the reference rung is not drawn against itself
            pts = [p for p in data["points"] if _series(p) == series and p.get(key) is not None
                   and not (key == "error_fem" and p["reference"])]
            if pts:
                ax.loglog([p["wall_time_s"] for p in pts], [max(p[key], FLOOR) for p in pts], marker,
                          color=color, ls="none", label=series)
        for t in THRESHOLDS:
            ax.axhline(t, color="0.7", lw=0.7, ls="--")
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_title(f"error against {title}", fontsize=9)
        ax.set_xlabel("wall time (s, 2 shared cores)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel(f"relative error of {data['quantity']}")
    save(fig, where, name)


def _cheapest_rows(data):
    rows = []
    for ref, _, _, key in _references(data):
        for solver in ("fem", "lattice"):
            cells = []
            for t in THRESHOLDS:
                c = data[key][solver][f"{t:.0%}"]
                cells.append("not reached" if c is None else
                             f"{c['label']} ({c['error']:.2%}, {c['wall_time_s']:.1f} s)")
            rows.append((ref, solver, *cells))
    return rows


def _scene(scene, title, where):
    data = load_record(f"ladder-{scene}")
    if data is None:
        return f"### {title}\n\nNo ladder data yet: `{COMMAND} {scene}`.\n\n"
    _figure(data, where, f"ladder-{scene}.png")
    rows = []
    for p in data["points"]:
        if "value" in p:
            rows.append((p["label"] + (" **(reference)**" if p["reference"] else ""), _size(p),
                         f"{p['value']:.6g}", _pct(p["error_closed_form"]), _pct(p["error_fem"]),
                         f"{p['wall_time_s']:.1f}"))
        else:
            rows.append((p["label"], "-", f"failed: {p['failed']}", "-", "-", "-"))
    refs = "; ".join(f"domain {r['domain']}: {r['value']:.6g}" if r["domain"] else f"{r['value']:.6g}"
                     for r in data["fem_converged"])
    cf = data["closed_form"]
    gaps = [p["error_closed_form"] for p in data["points"] if p["reference"] and "value" in p and cf]
    if gaps:
        refs += (f" (itself {', '.join(f'{g:.2%}' for g in gaps)} from "
                 f"{data['closed_form']['name']}: a rung closer than that to the closed form is "
                 f"closer by cancellation of its discretisation error, not by being better resolved)")
    closed = (f"Closed form: {cf['name']} = {cf['value']:.6g}; " if cf else
              "No closed form (the pull-off of a wrinkled surface has none): errors are against the "
              "converged FEM only; ")
    return (f"### {title}\n\n"
            f"{closed}converged FEM (the rung marked reference): {refs}. Command: `{data['command']}`.\n\n"
            + table(["rung", "size", data["quantity"], f"error vs {cf['name'] if cf else 'closed form'}",
                     "error vs converged FEM", "wall (s)"], rows)
            + "\nCheapest run reaching each error (wall time):\n\n"
            + table(["reference", "solver"] + [f"<= {t:.0%}" for t in THRESHOLDS], _cheapest_rows(data))
            + f"\n![error against wall time, {scene}](ladder-{scene}.png)\n\n")


def section(quick, where):
    return ("## Error against run time\n\n"
            "Each rung is one run of a solver at one resolution; its error is against the closed "
            "form and against the finest FEM rung on the same domain. FEM rungs name their element "
            "(P2 mixed Taylor-Hood, the solvers' default, or P2 / P1 displacement elements on the "
            "same meshes: the cost and error of the element order). Wall times were measured on "
            "two cores shared with other jobs (inflated, noisy). Read from the committed "
            "`reports/data/ladder-*.json` in both the full and the quick report.\n\n"
            + "".join(_scene(s, t, where) for s, t in SCENES))
