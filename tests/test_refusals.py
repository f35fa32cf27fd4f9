"""Bad and extreme input, and runs that reach no result: one clear line, the right exit code,
nothing written; results carry the checks they passed."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from fem_vs_lattice import memory
from fem_vs_lattice.cli import INTERRUPTED, NO_RESULT, main
from fem_vs_lattice.results import read_json

BAD_INPUT = 2

SMALL_JKR = ("--set", "L=40", "--set", "H=30", "--set", "R=10")
SMALL_WRINKLE_LATTICE = ("--set", "L=40", "--set", "lattice_H=10")

CASES = [
    # (argv, exit code, a piece of the message)
    # uniaxial
    (["uniaxial", "--set", "stretch=0"], BAD_INPUT, "stretch must be > 0"),
    (["uniaxial", "--set", "stretch=nan"], BAD_INPUT, "stretch must be finite"),
    (["uniaxial", "--set", "L=2.5"], BAD_INPUT, "L must be int"),
    (["uniaxial", "--set", "bogus=1"], BAD_INPUT, "has no parameter 'bogus'"),
    (["uniaxial", "--set", "stretch"], BAD_INPUT, "--set expects KEY=VALUE"),
    (["uniaxial", "--solver", "fem", "--set", "ftol=1e-3"], BAD_INPUT, "read by the lattice solver only"),
    (["uniaxial", "--set", "min_style=bfgs"], BAD_INPUT, "must be one of"),
    (["uniaxial", "--artefacts"], BAD_INPUT, "writes no artefacts"),
    (["jkr", "--solver", "fem", "--artefacts", "/etc/passwd"], BAD_INPUT, "is a file, not a folder"),
    (["uniaxial", "--json", "/proc/no/x.json"], BAD_INPUT, "cannot be written"),
    (["uniaxial", "--json", "{tmp}"], BAD_INPUT, "is a folder"),
    (["uniaxial", "--np", "0"], BAD_INPUT, "--np must be a whole number of MPI ranks"),
    (["uniaxial", "--set", "stretch=0.5"], NO_RESULT, "the lattice folded at stretch 0.5"),
    (["uniaxial", "--set", "stretch=0.2"], NO_RESULT, "the lattice folded at stretch 0.2"),
    (["uniaxial", "--set", "stretch=0.05"], NO_RESULT, "Likely causes: a load step too large"),
    (["uniaxial", "--solver", "fem", "--set", "stretch=0.5"], NO_RESULT,
     "the homogeneous state at stretch 0.5 is unstable (1 negative eigenvalues"),
    (["nosuchscene"], BAD_INPUT, "unknown scene 'nosuchscene'"),
    # wrinkle
    (["wrinkle", "--solver", "fem", "--set", "h=400"], BAD_INPUT, "must be smaller than the body height H = 300"),
    (["wrinkle", "--set", "h=60"], BAD_INPUT, "must be smaller than the body height lattice_H = 60"),
    (["wrinkle", "--set", "strain_max=1"], BAD_INPUT, "compressive strain below 0.5"),
    (["wrinkle", "--solver", "fem", "--set", "strain_step=1e-9"], BAD_INPUT, "more than 2000 steps"),
    (["wrinkle", "--set", "strain_max=0.005"], BAD_INPUT, "far below the wrinkling onset"),
    (["wrinkle", "--set", "strain_step=0.3"], BAD_INPUT, "must be smaller than strain_max"),
    (["wrinkle", "--set", "coarsest_spacing=16"], BAD_INPUT, "L = 337 must be a multiple of the coarsest spacing 16"),
    (["wrinkle", "--set", "L=336", "--set", "lattice_H=300", "--set", "coarsest_spacing=16",
      "--set", "min_style=cg"], BAD_INPUT, "a graded bilayer is relaxed by Newton only"),
    (["wrinkle", *SMALL_WRINKLE_LATTICE, "--set", "strain_max=0.02"], NO_RESULT,
     "is not below strain_max = 0.02"),
    # jkr
    (["jkr", "--solver", "fem", "--set", "rc=1"], BAD_INPUT, "cutoff rc = 1.0 must exceed sigma = 1.5"),
    (["jkr", "--set", "max_depth=-1"], BAD_INPUT, "max_depth must be > 0"),
    (["jkr", "--solver", "fem", "--set", "rc=2", "--set", "max_depth=0.5"], BAD_INPUT,
     "never brings the indenter within the cutoff"),
    (["jkr", *SMALL_JKR, "--set", "max_depth=1"], NO_RESULT, "no contact reached"),
    (["jkr", *SMALL_JKR, "--set", "max_depth=0.1"], NO_RESULT, "no contact reached"),
    (["jkr", "--set", "L=101", "--set", "H=50", "--set", "R=20"], BAD_INPUT, "L must be even"),
    (["jkr", "--set", "L=40", "--set", "H=30", "--set", "R=1"], BAD_INPUT, "too small for the lattice"),
    (["jkr", "--set", "L=40", "--set", "H=30", "--set", "R=200"], BAD_INPUT, "does not fit the block"),
    (["jkr", "--set", "L=100", "--set", "H=20", "--set", "R=20"], BAD_INPUT, "H = 20 is too small for the depth"),
    (["jkr", "--solver", "fem", "--np", "2"], BAD_INPUT, "only --solver lattice"),
    (["jkr", "--set", "coarsest_spacing=8", "--set", "min_style=cg"], BAD_INPUT,
     "cannot keep a graded lattice's hanging nodes tied"),
    (["jkr", "--set", "coarsest_spacing=8", "--set", "fine_rows=5"], BAD_INPUT,
     "fine_rows = 5 is too shallow"),
    (["jkr", "--set", "coarsest_spacing=8", "--set", "fine_rows=900"], BAD_INPUT, "H = 800 is too small for"),
    (["jkr", "--set", "coarsest_spacing=16"], BAD_INPUT, "L = 1000 must be a multiple of the coarsest spacing 16"),
    (["jkr", "--set", "coarsest_spacing=6"], BAD_INPUT, "coarsest_spacing must be a power of two"),
    # pulloff
    (["pulloff", "--set", "h=1000"], BAD_INPUT, "must be smaller than the body height H = 1000"),
    (["pulloff", "--solver", "fem", "--set", "strain=0.6"], BAD_INPUT, "strain must be in [0, 0.5)"),
    (["pulloff", "--set", "depth_step=0.001"], BAD_INPUT, "min_step <= depth_step <= max_step"),
    (["pulloff", "--set", "R=1"], BAD_INPUT, "too small for the lattice"),
    (["pulloff", "--solver", "fem", "--set", "rc=2", "--set", "max_depth=0.1"], BAD_INPUT,
     "never brings the indenter within the cutoff"),
    (["pulloff", "--solver", "fem", "--set", "cells_per_wavelength=2"], BAD_INPUT,
     "cells_per_wavelength must be > 3"),
    (["pulloff", "--solver", "fem", "--set", "eps=0.1,0.2"], BAD_INPUT, "eps must be float"),
    (["pulloff", "--solver", "fem", "--set", "protocol=published", "--set", "H=20", "--set", "L=84",
      "--set", "h=2"], BAD_INPUT, "would start about 106 above the crest"),
]


@pytest.mark.parametrize("argv, code, message", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_or_extreme_input_is_refused_with_one_line_and_nothing_written(
        argv, code, message, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    out = tmp_path / "record.json"
    full = ["run", *argv] + ([] if "--json" in argv else ["--json", str(out)])
    assert main(full) == code
    captured = capsys.readouterr()
    assert message in captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists()
    # no file in the run cache (a path's checkpoint folder may stay behind, empty)
    assert not [f for _, _, files in os.walk(os.environ["FEM_VS_LATTICE_RUNS"]) for f in files]


def test_a_lattice_too_large_for_memory_is_refused_before_any_work(monkeypatch, capsys):
    monkeypatch.setattr(memory, "available_bytes", lambda: 2.0**30)
    assert main(["run", "jkr"]) == BAD_INPUT                 # the paper's domain: 801,801 atoms
    err = capsys.readouterr().err
    assert "jkr/lattice: 801,801 atoms, about" in err and "pass --allow-large" in err
    # the estimate grows faster than the atoms (the factors' fill-in)
    assert memory.lattice_bytes(10**6) / 10**6 > memory.lattice_bytes(10**5) / 10**5


def test_a_result_carries_its_checks_and_the_record_is_recovered_from_the_run_cache(tmp_path, capsys):
    argv = ["run", "uniaxial", "--set", "stretch=0.7"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["checks"] == [first["checks"][0], "no free surface overlaps itself"]
    assert first["checks"][0].startswith("homogeneous: every atom within")
    # the same command with a --json it can write now: the record comes from the run cache
    out = tmp_path / "late.json"
    assert main([*argv, "--json", str(out)]) == 0
    captured = capsys.readouterr()
    again = read_json(out)
    assert "from the run cache" in captured.err and again == json.loads(captured.out)
    assert {**again, "provenance": None} == {**first, "provenance": None}
    assert again["provenance"]["from_cache"] and again["provenance"]["computed"] == first["provenance"]


def test_the_fem_s_homogeneous_state_is_stable_above_biot_and_says_so(capsys):
    assert main(["run", "uniaxial", "--solver", "fem", "--set", "stretch=0.6"]) == 0
    assert json.loads(capsys.readouterr().out)["checks"] == [
        "stable: no negative eigenvalue of the energy Hessian"]


def test_stdout_holds_the_record_alone_progress_goes_to_stderr(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "fem_vs_lattice", "run", "wrinkle",
                           *SMALL_WRINKLE_LATTICE, "--set", "strain_max=0.05", "--set", "strain_step=0.01"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)                          # the whole of stdout is the JSON record
    assert record["result"]["critical_strain"] < 0.05
    assert "wrinkle/lattice: strain" in proc.stderr and "wrinkle/lattice: 440 atoms" in proc.stderr
    assert record["checks"][0].startswith("onset ")


def _interruptible():
    """The child starts with SIGINT at its default and unblocked, as from a terminal: a test
    runner started in the background (a non-interactive shell's `&`) passes SIGINT on ignored,
    and Python then installs no KeyboardInterrupt for it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])


def test_ctrl_c_ends_a_run_with_one_line_exit_130_and_no_file(tmp_path):
    out = tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-m", "fem_vs_lattice", "run", "jkr", "--set", "L=100",
                             "--set", "H=50", "--set", "R=50", "--json", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_interruptible)
    deadline = time.time() + 120
    while time.time() < deadline:       # wait until the path runs (its first progress line)
        line = proc.stderr.readline()
        if "approach depth" in line:
            break
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == INTERRUPTED
    assert stderr.strip().splitlines()[-1] == ("fem-vs-lattice: interrupted; nothing written for "
                                               "the unfinished run")
    assert "Traceback" not in stderr and stdout == ""
    assert not out.exists() and not list(tmp_path.glob(".r.json*"))
