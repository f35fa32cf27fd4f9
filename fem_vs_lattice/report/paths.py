"""Report section: the path-following core, this checkout's against the one before it, from
the committed benchmark ``reports/data/paths-benchmark.json``
(``python -m fem_vs_lattice.studies.benchmarks.paths``)."""
from __future__ import annotations

from fem_vs_lattice.report.tools import load_record, table

COMMAND = "python -m fem_vs_lattice.studies.benchmarks.paths"


def _number(v, fmt="{:.4f}"):
    return fmt.format(v) if isinstance(v, (int, float)) and v is not None else "-"


def _rel(new, old):
    if not all(isinstance(v, (int, float)) for v in (new, old)) or old == 0:
        return "-"
    return f"{new / old - 1:+.3%}"


def _parts(run):
    """The sizes of a run record's paths: its wrinkled and flat ones, or the one."""
    size = run.get("size", {})
    return [size[k] for k in ("wrinkled", "flat") if isinstance(size.get(k), dict)] or [size]


def _work(run):
    """Factorisations and evaluations of a run record's size, summed over its paths."""
    total = {}
    for part in _parts(run):
        for key in ("factorizations", "force_evaluations", "evaluations", "newton_iterations"):
            if isinstance(part.get(key), (int, float)):
                total[key] = total.get(key, 0) + part[key]
    return total


def _cost(run):
    """The run's cost by kind of solver call (`paths.continuation._charge`), summed over its
    paths; {} for records from before the driver split it."""
    total = {}
    for part in _parts(run):
        for kind, c in (part.get("cost") or {}).items():
            t = total.setdefault(kind, dict.fromkeys(c, 0))
            for k, v in c.items():
                t[k] += v
    return total


def _cost_table(data):
    """Per case whose new run states it: calls, factorisations, evaluations and seconds of each
    kind of solver call, and the kind's share of the seconds in solver calls."""
    rows = []
    for name, entry in data["cases"].items():
        cost = _cost(entry.get("new", {}))
        seconds = sum(c["seconds"] for c in cost.values())
        for kind, c in cost.items():
            if c["calls"]:
                rows.append((name, kind, c["calls"], c["factorizations"], c["evaluations"],
                             f"{c['factorizations'] / c['calls']:.1f}", f"{c['seconds']:.1f}",
                             f"{c['seconds'] / seconds:.0%}" if seconds else "-"))
    if not rows:
        return ""
    return ("\nWhere the new runs' work goes, by kind of solver call: correctors whose step was taken, "
            "correctors rejected (a step too long, or the bisection of a branch's end), descents after a "
            "branch's end, pull-off refinements. Seconds are wall time inside the calls (the rest of a run "
            "is set-up, compression and measuring).\n\n"
            + table(["case", "kind", "calls", "factorisations", "evaluations", "factorisations per call",
                     "seconds", "share of the calls' seconds"], rows))


def section(quick, where):
    data = load_record("paths-benchmark")
    head = ("## Path-following core\n\n"
            "Every scene's path is followed by one driver (`fem_vs_lattice/paths/`): secant predictor, "
            "the solver's Newton corrector, stability by the inertia of the factorisation, the end of a "
            "stable branch located by bisection on the load to the smallest step (on the lattice's sawtooth, "
            "by steps aimed at the end its last equally spaced ends predict), the jump to the other "
            "branch by a descent from the last stable state (the lattice's: L-BFGS preconditioned with the "
            "factorised Hessian, then Newton; the FEM's: Newton). Below: each case run with this checkout's "
            f"core and, where affordable, the core before it, side by side (`{COMMAND}`; each run in its "
            "own process with an empty run cache). The machine is shared and the old and new runs of a case "
            "did not run at the same time, each beside another job: the iteration, factorisation and "
            "evaluation counts are the comparable measure, the wall times only roughly. The old core is "
            "the commit named in each row: the core before `fem_vs_lattice/paths/` (whose Newton "
            "iterations are those of its accepted steps and whose factorisations were not counted), or "
            "the driver before the latest changes to its predictor and correctors.\n\n")
    if not data:
        return head + "No benchmark record committed yet.\n"
    rows = []
    for name, entry in data["cases"].items():
        new, old = entry.get("new", {}), entry.get("old", {})
        earlier = ""
        if not old:
            # no side-by-side run (the old core too slow here): the last earlier run that finished,
            # of another commit and at another time, marked as such
            old = next((e for e in reversed(entry.get("earlier", [])) if "failed" not in e), {})
            earlier = " (earlier run, not side by side)" if old else ""
        key = "normalized_pull_off" if "normalized_pull_off" in new else "pull_off_force"
        wn, wo = _work(new), _work(old)
        rows.append((name, f"`{entry['command']}`", f"`{old.get('commit', '-')}`{earlier} / `{new.get('commit', '-')}`",
                     _number(old.get("wall_time_s"), "{:.0f}"), _number(new.get("wall_time_s"), "{:.0f}"),
                     (f"{old['wall_time_s'] / new['wall_time_s']:.1f}x" if old.get("wall_time_s") and new.get("wall_time_s")
                      and "failed" not in old and "failed" not in new else "-"),
                     key.replace("_", " "), _number(old.get(key)), _number(new.get(key)), _rel(new.get(key), old.get(key)),
                     _number(wo.get("newton_iterations"), "{:.0f}") + " / " + _number(wn.get("newton_iterations"), "{:.0f}"),
                     _number(wo.get("factorizations"), "{:.0f}") + " / " + _number(wn.get("factorizations"), "{:.0f}"),
                     _number(wo.get("force_evaluations", wo.get("evaluations")), "{:.0f}") + " / "
                     + _number(wn.get("force_evaluations", wn.get("evaluations")), "{:.0f}"),
                     "; ".join(x for x in (f"old failed: {old['failed']}" if "failed" in old else "",
                                           f"new failed: {new['failed']}" if "failed" in new else "") if x)))
    orderings = data.get("orderings", {})
    ordering = ("" if not orderings else
                "\nOne factorisation of a lattice Hessian (free dofs at the lattice's positions) in SuperLU's "
                "minimum degree and in the geometric nested dissection; the lattice's Newton takes the one "
                "with fewer entries in the factors (`paths.lattice_indentation.lattice_ordering`, once per "
                "path):\n\n"
                + table(["case", "atoms", "free dofs", "minimum degree (s)", "its factor entries",
                         "nested dissection (s)", "its factor entries", "dissection's ordering (s)", "chosen"],
                        [(f"`{name}`", f"{o['atoms']:,}", f"{o['dofs']:,}",
                          f"{o['minimum_degree']['factorization_s']:.2f}", f"{o['minimum_degree']['factor_entries']:.2e}",
                          f"{o['nested_dissection']['factorization_s']:.2f}",
                          f"{o['nested_dissection']['factor_entries']:.2e}",
                          f"{o['nested_dissection_ordering_s']:.2f}", o["chosen"].replace("_", " "))
                         for name, o in orderings.items()]))
    return head + table(["case", "command", "commits old / new", "old wall (s)", "new wall (s)", "wall old / new", "number", "old", "new",
                         "new vs old", "Newton iterations old / new", "factorisations old / new",
                         "evaluations old / new", "note"], rows) + \
        f"\n{data.get('machine', '')}.\n" + ordering + _cost_table(data)
