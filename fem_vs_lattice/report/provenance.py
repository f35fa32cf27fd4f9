"""Report appendix: how each committed data file was made, one row per file in reports/data/.

A row is read from the file's own ``"provenance"`` block (`fem_vs_lattice.provenance`). A file
committed before the block existed shows the command and code version it records at its top
level (``command``, ``code_version``) and "not recorded" for everything else: the appendix
states what the file says, never a value it does not hold.
"""
from __future__ import annotations

import glob
import os

from fem_vs_lattice.report.tools import REPORTS, table
from fem_vs_lattice.results import read_json

NOT_RECORDED = "not recorded"
HEADER = ["file", "command", "code version", "date (UTC)", "load (1 min, start → end)",
          "cached / resumed"]


def _cell(text):
    """A table cell: one line, no column separator."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _code(text):
    return f"`{_cell(text)}`"


def _code_version(version):
    """The store's hashes per solver, then the git commit (marked dirty where the code differed
    from it)."""
    hashes = ", ".join(f"{solver} `{h}`" for solver, h in version.items()
                       if solver not in ("git_commit", "git_dirty"))
    commit = version.get("git_commit")
    git = ("git: unknown" if commit is None
           else f"git `{commit[:10]}`" + (" (dirty)" if version.get("git_dirty") else ""))
    return f"{hashes}; {git}"


def _reuse(block):
    """What the block says of reuse: run cache, path cache, checkpoints, earlier runs."""
    parts = []
    cached = block.get("from_cache")
    if cached is True:
        made = (block.get("computed") or {}).get("date_utc")
        parts.append("from the run cache" + (f" (computed {_date(made)})" if made else ""))
    elif cached is False or cached == []:
        parts.append("computed")
    elif cached:
        # a sweep names its points by index, a ladder its rungs by label
        parts.append("from the cache: " + ", ".join(f"point {c}" if isinstance(c, int) else str(c)
                                                    for c in cached))
    if block.get("cached_paths"):
        parts.append("paths from the path cache: " + ", ".join(block["cached_paths"]))
    if block.get("resumed_paths"):
        parts.append("resumed from checkpoints: " + ", ".join(
            f"{name} ({seconds:,.0f} s before)" for name, seconds in block["resumed_paths"].items()))
    if block.get("earlier"):
        n = len(block["earlier"])
        parts.append(f"updates a file written by {n} earlier run{'s' if n > 1 else ''}")
    return "; ".join(parts) or NOT_RECORDED


def _date(iso):
    return iso[:16].replace("T", " ")


def row(name, data) -> tuple:
    """The appendix's row of the data file ``name`` holding ``data``."""
    block = data.get("provenance") if isinstance(data, dict) else None
    if not isinstance(block, dict):
        own = data if isinstance(data, dict) else {}
        command = own.get("command")
        version = own.get("code_version")
        return (name, _code(command) if isinstance(command, str) else NOT_RECORDED,
                f"{own.get('solver', '')} `{version}`".lstrip() if isinstance(version, str) else NOT_RECORDED,
                NOT_RECORDED, NOT_RECORDED, NOT_RECORDED)
    machine = block["machine"]
    load = (f"{machine['load_start'][0]:.2f} → {machine['load_end'][0]:.2f} "
            f"({machine['cores']} cores)")
    return (name, _code(block["command"]), _code_version(block["code_version"]),
            _date(block["date_utc"]), load, _cell(_reuse(block)))


def section(quick, where, data_dir=None):
    """The appendix page: a row per JSON file of ``data_dir`` (default reports/data/)."""
    data_dir = data_dir or os.path.join(REPORTS, "data")
    files = {os.path.basename(f): read_json(f) for f in sorted(glob.glob(os.path.join(data_dir, "*.json")))}
    rows = [row(name, data) for name, data in files.items()]
    with_block = sum(isinstance(d, dict) and isinstance(d.get("provenance"), dict) for d in files.values())
    return ("## Provenance of the data files\n\n"
            f"{with_block} of {len(rows)} files in `reports/data/` carry a provenance block (the "
            "`provenance` key their writer adds: the command, the code version as the run cache's "
            "hash of the parsed code per solver and the git commit, the start date, the machine's "
            "1-minute load average at the start and at the write, and what came from a cache or "
            "a checkpoint). The others were committed before the block existed: their row gives "
            f"the command and code version they record, and \"{NOT_RECORDED}\" for the rest.\n\n"
            + table(HEADER, rows))
