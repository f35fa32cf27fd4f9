"""How a result file was made, kept in the file itself: its ``"provenance"`` block.

Every writer of a run record or a study's data file starts a :class:`Provenance` when its work
starts and adds ``Provenance.block()`` (or, for a run record, ``Provenance.stamp``) as the
record's ``"provenance"`` key when it writes: the command as typed, the code version (the run
cache's hash of the parsed code per solver, `store.code_versions`, and the git commit and
whether the code was changed from it, when git can tell), the UTC start date, the machine's
cores and load average at start and at the write, the wall time, and what the writer knows of
reuse (run cache, path cache, checkpoints). The report's provenance appendix reads these blocks,
so a file's history lives beside its numbers instead of in the report's text.
"""
from __future__ import annotations

import datetime
import os
import shlex
import subprocess
import sys
import time

from fem_vs_lattice.results import REPOSITORY
from fem_vs_lattice.store import code_versions

#: seconds a git query may take before the commit is given as unknown (a hung or slow git must
#: never hold up a run)
GIT_TIMEOUT_S = 10.0


def command_line(argv=None) -> str:
    """The command as a user types it: ``fem-vs-lattice`` and ``argv`` for the command line
    (which hands its own arguments), else this process's ``sys.argv``: the console script by
    its name, a module of this repository as ``python -m package.module``, anything else as
    ``python`` and its arguments."""
    if argv is not None:
        return shlex.join(["fem-vs-lattice", *argv])
    first, rest = sys.argv[0], sys.argv[1:]
    path = os.path.abspath(first)
    if os.path.basename(first) == "fem-vs-lattice":
        return shlex.join(["fem-vs-lattice", *rest])
    if first.endswith(".py") and path.startswith(REPOSITORY + os.sep):
        module = os.path.relpath(path, REPOSITORY)[:-3].replace(os.sep, ".").removesuffix(".__main__")
        return shlex.join(["python", "-m", module, *rest])
    return shlex.join(["python", first, *rest])


def _git(*args):
    """Output of a git command in the repository, or None when git cannot answer (no git, not a
    checkout, an error, too slow)."""
    try:
        out = subprocess.run(["git", "-C", REPOSITORY, *args], capture_output=True, text=True,
                             timeout=GIT_TIMEOUT_S)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def git_state() -> dict:
    """{"git_commit", "git_dirty"}: the checked-out commit and whether tracked files outside
    reports/ differ from it (the report's pages and data are what the writers rewrite, so they
    do not count); both None where git cannot tell."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)reports")
    return {"git_commit": commit.strip() if commit else None,
            "git_dirty": None if commit is None or status is None else bool(status.strip())}


def _load() -> list:
    """The machine's load average over 1, 5 and 15 minutes (`os.getloadavg`), to 0.01."""
    return [round(x, 2) for x in os.getloadavg()]


class Provenance:
    """The provenance of the files one piece of work writes, started when the work starts."""

    def __init__(self, command=None):
        """``command``: the command as typed (default: `command_line()` of this process)."""
        self.command = command or command_line()
        self.date_utc = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        self.load_start = _load()
        self.git = git_state()
        self._tic = time.perf_counter()

    def block(self, **known) -> dict:
        """The ``"provenance"`` block as of now. ``known``: what the writer knows of reuse, as
        ``from_cache`` (a run record: True / False; a file of several runs: the labels of those
        taken from a cache), ``cached_paths`` and ``resumed_paths`` (paths taken from the path
        cache or resumed from a checkpoint) and ``computed`` (a cached record's own block). The
        wall time is taken first, so that it holds the work and not the hashing of the code."""
        wall = time.perf_counter() - self._tic
        return {"command": self.command,
                "code_version": {**code_versions(), **self.git},
                "date_utc": self.date_utc,
                "machine": {"cores": os.cpu_count(), "load_start": self.load_start,
                            "load_end": _load()},
                "wall_time_s": wall,
                **known}

    def update(self, data, **known) -> dict:
        """``data`` (a file written in parts by several runs, read back before each write) with
        this work's block (``known`` as in `block`); the blocks of the other runs that wrote
        it are kept, latest first, in the block's ``earlier`` list."""
        before = data.get("provenance")
        earlier = [] if before is None else [{k: v for k, v in before.items() if k != "earlier"},
                                             *before.get("earlier", [])]
        earlier = [b for b in earlier if (b.get("command"), b.get("date_utc"))
                   != (self.command, self.date_utc)]            # this run's own earlier write
        return {**data, "provenance": {**self.block(**known), **({"earlier": earlier} if earlier else {})}}

    def stamp(self, record, from_cache) -> dict:
        """The run ``record`` with this work's block: whether it came from the run cache (then
        the block it was made with, if it has one, as ``computed``) and which of its paths
        (``size.<path>``) were taken from the path cache or resumed from a checkpoint."""
        known = {"from_cache": from_cache, **path_reuse(record.get("size"))}
        if from_cache:
            known["computed"] = record.get("provenance")
        return {**record, "provenance": self.block(**known)}


def path_reuse(size) -> dict:
    """{"cached_paths": [...], "resumed_paths": {name: wall time before the last resume}} of a
    run record's ``size`` (the ``pulloff`` scene's per-path entries); empty for a record whose
    paths were all computed whole."""
    paths = {name: s for name, s in (size or {}).items() if isinstance(s, dict)}
    cached = [name for name, s in paths.items() if s.get("path_from_cache")]
    resumed = {name: s["resumed"][-1]["wall_time_s"] for name, s in paths.items()
               if s.get("resumed") and not s.get("path_from_cache")}
    return {**({"cached_paths": cached} if cached else {}),
            **({"resumed_paths": resumed} if resumed else {})}
