"""The provenance block of a data file and the report's appendix that reads it."""
import json
import os
import subprocess
import sys

from fem_vs_lattice import provenance
from fem_vs_lattice.provenance import Provenance, command_line, path_reuse
from fem_vs_lattice.report.provenance import NOT_RECORDED, row, section
from fem_vs_lattice.results import REPOSITORY

BLOCK = {"command": "python -m fem_vs_lattice.studies.ladder jkr",
         "code_version": {"lattice": "00dd5906c1c0f2b5", "fem": "885e8bb08f8c50c8",
                          "git_commit": "359bfe5a75663ab7631a553241f653b5b15d9a09", "git_dirty": True},
         "date_utc": "2026-01-02T03:04:05+00:00",
         "machine": {"cores": 2, "load_start": [2.16, 2.1, 2.3], "load_end": [3.5, 2.4, 2.3]},
         "wall_time_s": 12.5, "from_cache": ["fem scene default"],
         "resumed_paths": {"wrinkled": 1234.0}}


def test_the_appendix_reads_the_block_and_says_what_an_older_file_does_not_record(tmp_path):
    assert row("ladder-jkr.json", {"points": [], "provenance": BLOCK}) == (
        "ladder-jkr.json", "`python -m fem_vs_lattice.studies.ladder jkr`",
        "lattice `00dd5906c1c0f2b5`, fem `885e8bb08f8c50c8`; git `359bfe5a75` (dirty)",
        "2026-01-02 03:04", "2.16 → 3.50 (2 cores)",
        "from the cache: fem scene default; resumed from checkpoints: wrinkled (1,234 s before)")
    # committed before the block: its own command and code version, nothing else
    old = {"scene": "wrinkle", "solver": "lattice", "command": "fem-vs-lattice run wrinkle",
           "code_version": "fd1296a54ba6ee25"}
    assert row("old.json", old) == ("old.json", "`fem-vs-lattice run wrinkle`", "lattice `fd1296a54ba6ee25`",
                                    NOT_RECORDED, NOT_RECORDED, NOT_RECORDED)
    assert row("bare.json", {"cases": []}) == ("bare.json", *[NOT_RECORDED] * 5)
    (tmp_path / "a.json").write_text(json.dumps({"provenance": BLOCK}))
    (tmp_path / "b.json").write_text(json.dumps(old))
    page = section(False, None, data_dir=str(tmp_path))
    assert page.startswith("## Provenance of the data files\n\n1 of 2 files")
    assert "| a.json | `python -m" in page and "| b.json | `fem-vs-lattice run wrinkle` |" in page


def test_a_cached_record_is_stamped_as_such_and_keeps_the_block_it_was_made_with():
    made = Provenance("fem-vs-lattice run pulloff").stamp(
        {"size": {"wrinkled": {"path_from_cache": False, "resumed": [{"wall_time_s": 60.0}]},
                  "flat": {"path_from_cache": True}, "dofs": 10}}, from_cache=False)
    block = made["provenance"]
    assert block["from_cache"] is False and "computed" not in block
    assert block["cached_paths"] == ["flat"] and block["resumed_paths"] == {"wrinkled": 60.0}
    again = Provenance("fem-vs-lattice run pulloff --json x.json").stamp(made, from_cache=True)
    assert again["provenance"]["from_cache"] is True and again["provenance"]["computed"] == block
    assert path_reuse({"flat": {"path_from_cache": False}, "dofs": 10}) == {}


def test_a_file_written_in_parts_keeps_the_blocks_of_the_other_runs():
    first = Provenance("python -m fem_vs_lattice.studies.benchmarks.graded onset-uniform")
    data = first.update({"onset": 1})
    assert "earlier" not in data["provenance"]
    assert "earlier" not in first.update(data)["provenance"]      # its own second write replaces
    second = Provenance("python -m fem_vs_lattice.studies.benchmarks.graded jkr").update({**data, "jkr": 2})
    assert second["provenance"]["command"].endswith("graded jkr")
    assert second["provenance"]["earlier"] == [data["provenance"]]


def test_the_command_is_written_as_typed(monkeypatch):
    assert command_line(["run", "jkr", "--set", "R=90"]) == "fem-vs-lattice run jkr --set R=90"
    module = os.path.join(REPOSITORY, "fem_vs_lattice", "studies", "ladder.py")
    monkeypatch.setattr(sys, "argv", [module, "jkr"])
    assert command_line() == "python -m fem_vs_lattice.studies.ladder jkr"
    monkeypatch.setattr(sys, "argv", ["/venv/bin/fem-vs-lattice", "report", "--quick"])
    assert command_line() == "fem-vs-lattice report --quick"
    monkeypatch.setattr(sys, "argv", ["/elsewhere/script.py", "a b"])
    assert command_line() == "python /elsewhere/script.py 'a b'"


def test_without_git_the_commit_is_unknown_and_nothing_fails(monkeypatch):
    def no_git(*args, **kwargs):
        raise FileNotFoundError("git")

    monkeypatch.setattr(subprocess, "run", no_git)
    block = Provenance("x").block()
    assert block["code_version"]["git_commit"] is None and block["code_version"]["git_dirty"] is None
    assert row("x.json", {"provenance": block})[2].endswith("; git: unknown")
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(a, 128, "", "no repo"))
    assert provenance.git_state() == {"git_commit": None, "git_dirty": None}
