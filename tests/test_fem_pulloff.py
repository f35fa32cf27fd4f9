"""FEM pull-off of a wrinkled bilayer (paper Sec. 5): the flat homogeneous limit is the JKR
cylinder, the compressed state is cached and reused, the wrinkled surface detaches in jumps."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fem.pulloff import wrinkled_state
from fem_vs_lattice.paths.indentation import depth_controls, fem_pull_off
from fem_vs_lattice.physics.adhesion import gap_to_cylinder, lattice_adhesion_law
from fem_vs_lattice.physics.contact import contact_edge_gap, contact_half_width
from fem_vs_lattice.physics.references import jkr_pull_off_contact_radius, jkr_pull_off_force
from fem_vs_lattice.physics.surface import surface_amplitude

LAW = lattice_adhesion_law(0.5, 1.5, 6.0)
EDGE = contact_edge_gap(LAW)

# Gf = Gs: the "bilayer" is one homogeneous block, periodic in x, bottom held in y. The
# indenter is much smaller than the cell, so its pull-off is the JKR one of a half space.
HOMOGENEOUS = dict(Gs=2.0, lam_s=40.0, Gf=2.0, lam_f=40.0, h=2.0, L=100.0, H=50.0)


@pytest.fixture(scope="module")
def flat_cycle(tmp_path_factory):
    cache = tmp_path_factory.mktemp("pulloff-cache")
    return _homogeneous_cycle(cache), cache


def test_flat_homogeneous_bilayer_pulls_off_as_the_jkr_cylinder(flat_cycle):
    """strain 0 and Gf = Gs: a flat homogeneous periodic block. R = 50 on 100 x 50, eps = 0.5:
    the pull-off force and contact radius follow Eqs. 5 and 6. Measured: 18.27 against 18.15
    (+0.6 %), a = 6.95 against 6.94 (the JKR block of tests/test_fem_jkr.py, same size, sides
    held instead of periodic: +1.2 % and +3 %); 10 % leaves room for the law's finite range, the
    small block and the mesh. One pull-in and one pull-off jump, nothing else (the flat curve
    is smooth)."""
    r, _ = flat_cycle
    assert r["complete"]
    assert [j["phase"] for j in r["jumps"]] == ["approach", "retraction"]
    assert r["pull_off_force"] == pytest.approx(jkr_pull_off_force(2.0, 50.0, LAW.gamma), rel=0.10)
    assert r["pull_off_contact_radius"] == pytest.approx(jkr_pull_off_contact_radius(2.0, 50.0, LAW.gamma),
                                                         rel=0.10)
    assert np.all(np.isfinite(r["curve"]["force"])) and r["min_J"] > 0
    pull_off = r["jumps"][-1]
    assert abs(pull_off["force_after"]) < 0.05 * r["pull_off_force"]
    assert r["wrinkle_state"]["n_waves"] == 2 and not r["wrinkle_state"]["from_cache"]
    # strain 0: the surface is flat up to the seed imperfection (1e-3)
    assert surface_amplitude(r["wrinkle_state"]["surface_y"]) < 2e-3


def test_compressed_state_is_read_from_the_cache(flat_cycle):
    """The second request for the same parameters loads the stored state: flagged, identical."""
    r, cache = flat_cycle
    p = HOMOGENEOUS
    again = wrinkled_state(p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"], p["L"], p["H"], 0.0, n_waves=2,
                           cache_dir=cache)
    assert again.info["from_cache"] and again.info["cache_file"] == r["wrinkle_state"]["cache_file"]
    assert np.array_equal(again.info["surface_y"], r["wrinkle_state"]["surface_y"])
    other = wrinkled_state(p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"], p["L"], p["H"], 0.0, n_waves=2,
                           seed_amplitude=2e-3, cache_dir=cache)
    assert not other.info["from_cache"]                       # another key: computed


def test_a_compression_goes_on_from_the_cached_strain_on_its_way(tmp_path):
    """Every output strain is cached; a longer path starts from the highest one cached and ends
    in the state a path from strain 0 reaches (each segment starts afresh from its lower end)."""
    p = HOMOGENEOUS
    args = (p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"], p["L"], p["H"])
    first = wrinkled_state(*args, 0.02, n_waves=2, cache_dir=tmp_path)
    assert first.info["continued_from"] == [] and len(list(tmp_path.glob("wrinkled-*.npz"))) == 2
    longer = wrinkled_state(*args, 0.03, n_waves=2, cache_dir=tmp_path)
    assert longer.info["continued_from"] == [0.02] and not longer.info["from_cache"]
    assert longer.info["newton_iterations"] > first.info["newton_iterations"]
    direct = wrinkled_state(*args, 0.03, n_waves=2)
    assert np.abs(longer.state.u - direct.state.u).max() < 1e-9 * np.abs(direct.state.u).max()
    assert longer.info["newton_iterations"] == direct.info["newton_iterations"]
    # between two output strains: from the cached 0.01
    assert wrinkled_state(*args, 0.015, n_waves=2, cache_dir=tmp_path).info["continued_from"] == [0.01]


@pytest.mark.parametrize("change, message", [(dict(strain=-0.1), "strain must be in"),
                                             (dict(n_waves=0), "n_waves must be a positive integer")])
def test_bad_input_is_refused_with_a_clear_error(change, message):
    p = {**HOMOGENEOUS, "strain": 0.0, "n_waves": 2, **change}
    with pytest.raises(ValueError, match=message):
        wrinkled_state(p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"], p["L"], p["H"], p["strain"],
                       n_waves=p["n_waves"])


# Gf/Gs = 100, h = 2 (wavelength about 40): four wrinkles, compressed 10 %, under R = 200.
WRINKLED = dict(Gs=2.0, lam_s=40.0, Gf=200.0, lam_f=4000.0, h=2.0, L=162.0, H=80.0)


@pytest.mark.slow
def test_wrinkled_surface_detaches_in_force_jumps(tmp_path):
    """The crests under the indenter snap in and let go one at a time: more than one jump on
    retraction, each listed with the force before and after (its size), the path stays
    admissible (7,757 unknowns)."""
    p = WRINKLED
    r = fem_pull_off(p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"], p["L"], p["H"], 200.0, LAW, 0.1,
                     n_waves=4, max_depth=8.0, gap_function=gap_to_cylinder, contact_edge_gap=EDGE,
                     cache_dir=tmp_path)
    assert r["complete"] and r["min_J"] > 0 and np.all(np.isfinite(r["curve"]["force"]))
    assert surface_amplitude(r["wrinkle_state"]["surface_y"]) > 1.0          # wrinkled (h = 2)
    retraction = [j for j in r["jumps"] if j["phase"] == "retraction"]
    assert len(retraction) >= 2
    curve = r["curve"]
    marked = [i for i, jump in enumerate(curve["jump"]) if jump]
    assert len(marked) == len(r["jumps"])
    for i, j in zip(marked, r["jumps"]):            # the list is the marked steps, in order
        assert (curve["phase"][i], curve["depth"][i], curve["force"][i]) == (j["phase"], j["depth"], j["force_after"])
        assert abs(j["force_after"] - j["force_before"]) > 1.0   # a jump in force, listed with its size
    assert r["pull_off_force"] == pytest.approx(-min(curve["force"]), rel=1e-12)


class _Interrupted(Exception):
    pass


def _homogeneous_cycle(cache, max_force_change=3.0, **options):
    p = HOMOGENEOUS
    return fem_pull_off(p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"], p["L"], p["H"], 50.0, LAW, 0.0,
                        n_waves=2, max_depth=4.5,
                        controls=depth_controls("fem", p["Gs"], LAW.gamma, 50.0, max_force_change=max_force_change),
                        gap_function=gap_to_cylinder, contact_edge_gap=EDGE, contact_half_width=contact_half_width,
                        cache_dir=cache, **options)


@pytest.mark.parametrize("stop_at", [0.3, 0.7])   # during the approach, during the retraction
def test_an_interrupted_depth_path_resumes_from_its_checkpoint_to_the_same_curve(flat_cycle, tmp_path, stop_at):
    """A run stopped after some depth steps (here by its progress callback; in use by a killed
    process) leaves its checkpoint: saved after every step (checkpoint_every = 0), so it holds
    all but the step it stopped in. The next call resumes there and gives the uninterrupted
    run's curve: the same depth steps and jumps, forces to round-off, and removes the file."""
    r, cache = flat_cycle
    file = tmp_path / "path.checkpoint"
    stop = int(stop_at * len(r["curve"]["depth"]))
    seen = []

    def progress(point):
        seen.append(point.load)
        if len(seen) == stop:
            raise _Interrupted

    with pytest.raises(_Interrupted):
        _homogeneous_cycle(cache, progress=progress, checkpoint=file, checkpoint_every=0.0)
    assert file.exists()
    again = _homogeneous_cycle(cache, checkpoint=file)
    assert again["complete"] and not file.exists()
    assert again["curve"]["depth"] == pytest.approx(r["curve"]["depth"], abs=1e-9)
    assert again["curve"]["force"] == pytest.approx(r["curve"]["force"], rel=1e-6, abs=1e-6)
    assert [j["depth"] for j in again["jumps"]] == pytest.approx([j["depth"] for j in r["jumps"]], abs=1e-9)


def test_a_checkpoint_of_another_path_is_refused(flat_cycle, tmp_path):
    """Other depth steps than the saved path's: a clear error, not a resumed wrong path."""
    _, cache = flat_cycle
    file = tmp_path / "path.checkpoint"

    def stop(point):
        if point.phase == "retraction":
            raise _Interrupted

    with pytest.raises(_Interrupted):
        _homogeneous_cycle(cache, progress=stop, checkpoint=file)    # saved at the end of the approach
    with pytest.raises(ValueError, match="is of another path"):
        _homogeneous_cycle(cache, max_force_change=2.0, checkpoint=file)


def test_a_killed_path_resumes_from_its_checkpoint_to_the_same_pull_off(flat_cycle, tmp_path):
    """The homogeneous cycle in a process of its own, saving after every step, killed (SIGKILL:
    no handler runs) once its checkpoint exists; the same command again resumes there (says so
    on stderr, the record lists the resume) and reaches the uninterrupted run's pull-off."""
    r, cache = flat_cycle
    file, out = tmp_path / "path.checkpoint", tmp_path / "out.json"
    script = (f"import json, sys; sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
              "from test_fem_pulloff import _homogeneous_cycle\n"
              f"r = _homogeneous_cycle({str(cache)!r}, checkpoint={str(file)!r}, checkpoint_every=0.0)\n"
              f"open({str(out)!r}, 'w').write(json.dumps({{k: r[k] for k in ('pull_off_force', 'resumed', 'curve', 'cpu_time_s')}}))\n")
    first = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not file.exists() and first.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)                                 # a few depth steps further on
    first.send_signal(signal.SIGKILL)
    assert first.wait() == -signal.SIGKILL and file.exists() and not out.exists()
    again = subprocess.run([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"checkpoint {file}: resumed at " in again.stderr
    resumed = json.loads(out.read_text())
    (where,) = resumed["resumed"]
    assert where["depth"] in resumed["curve"]["depth"] and where["wall_time_s"] > 0 and where["cpu_time_s"] > 0
    assert resumed["cpu_time_s"] > where["cpu_time_s"]
    assert resumed["pull_off_force"] == pytest.approx(r["pull_off_force"], rel=1e-9)
    assert resumed["curve"]["depth"] == pytest.approx(r["curve"]["depth"], abs=1e-12)
    assert not file.exists()
