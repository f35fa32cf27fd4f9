"""Report section: the stability matrix on stiff and extreme cases (`fem_vs_lattice.studies.stability`).

Both the full and the quick report read the committed reports/data/stability.json (the matrix
takes tens of minutes); `python -m fem_vs_lattice.studies.stability` regenerates it.
"""
from __future__ import annotations

from fem_vs_lattice.report.tools import load_record, table
from fem_vs_lattice.studies.stability import COMMAND

SOLVERS = ("lattice", "fem")


def _number(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _outcome(cell):
    if cell["outcome"] == "converged":
        text = "converged: " + ", ".join(f"{k} = {_number(v)}" for k, v in cell["key"].items())
        return text + (f" ({cell['note']})" if cell.get("note") else "")
    if cell["outcome"] == "not run":        # the message says "not run: why"
        return cell["message"]
    error = f"{cell['error']}: " if cell.get("error") else ""
    # table cells hold one line; the message is kept verbatim otherwise
    return f"{cell['outcome']}: {error}{cell['message']}".replace("|", "/").replace("\n", " ")


def _counts(cell):
    counts = cell.get("counts") or {}
    return ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in counts.items()) or "-"


def _wall(cell):
    return "-" if cell.get("wall_time_s") is None else f"{cell['wall_time_s']:.1f}"


#: relative difference of the key results above which a row is called out under the table
DISAGREE = 0.10


def _difference(row):
    """(key, lattice / FEM - 1) of the first key result both solvers converged to, or None."""
    lat, fem = row["lattice"], row["fem"]
    if lat["outcome"] != "converged" or fem["outcome"] != "converged":
        return None
    for k, v in lat["key"].items():
        if not k.startswith("eq") and isinstance(v, float) and isinstance(fem["key"].get(k), float):
            return k, v / fem["key"][k] - 1.0
    return None


def section(quick, where):
    data = load_record("stability")
    if data is None:
        return f"## Stability on stiff and extreme cases\n\nNo data yet: `{COMMAND}`.\n"
    header = ["case", "domain / setup"]
    for s in SOLVERS:
        header += [f"{s}: outcome", f"{s}: iterations / force evaluations", f"{s}: wall (s)"]
    header.append("lattice vs FEM")
    rows, apart = [], []
    for row in data["rows"]:
        cells = [row["case"], row["description"]]
        for s in SOLVERS:
            cells += [_outcome(row[s]), _counts(row[s]), _wall(row[s])]
        diff = _difference(row)
        cells.append("-" if diff is None else f"{diff[0]} {diff[1]:+.1%}")
        rows.append(cells)
        if diff is not None and abs(diff[1]) > DISAGREE:
            apart.append(f"{row['case']} ({diff[0]}: lattice {row['lattice']['key'][diff[0]]:.4g}, "
                         f"FEM {row['fem']['key'][diff[0]]:.4g}, {diff[1]:+.1%})")
    if apart:
        notes = ("\nBoth solvers converged but differ by more than "
                 f"{DISAGREE:.0%} on: {'; '.join(apart)}. These are limits of agreement, not "
                 "failures: each solver is stable there, and the report does not claim that "
                 "the two agree in these rows.\n")
    else:
        notes = ""
    return ("## Stability on stiff and extreme cases\n\n"
            "Outcome: converged (with its key result), stopped (a documented refusal or stop, "
            "message as raised), failed (anything else), timed out (still running at the matrix's time limit), not run (cost). Read from the committed "
            f"`reports/data/stability.json` in both reports; command: `{COMMAND}`. "
            "Wall times: two cores shared with other jobs.\n\n" + table(header, rows) + notes)
