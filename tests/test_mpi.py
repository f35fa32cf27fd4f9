"""`run --np N`: LAMMPS on N MPI ranks of the mpich wheel gives the numbers of one rank, and a
parallel run finishes or fails, never hangs: every run here is a subprocess with a time limit."""
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fem_vs_lattice.mpi_launch import available_cores, check_ranks, mpiexec_path
from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
from fem_vs_lattice.physics.references import jkr_pull_off_force, uniaxial_plane_strain
from fem_vs_lattice.scenes.base import SceneError

needs_two_cores = pytest.mark.skipif(available_cores() < 2, reason="needs 2 cores for 2 MPI ranks")

#: time limit of one subprocess (each takes 1 to 100 s on 2 shared cores): a hang fails the test
TIMEOUT_S = 300


def _command(cmd, timeout=TIMEOUT_S, **kwargs):
    """CompletedProcess of `cmd`, started in a process group of its own. Past `timeout` seconds
    the whole group is killed (a relaunch's mpiexec, and with it its ranks, is a grandchild that
    killing the child alone would leave running) and the test fails."""
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          start_new_session=True, **kwargs) as proc:
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
            pytest.fail(f"{' '.join(map(str, cmd))} did not finish in {timeout} s; stderr ends:\n"
                        f"{err[-3000:]}")
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _run(tmp_path, scene, ranks, *sets):
    """`run SCENE --solver lattice --np ranks` with its own run cache (a two-rank run must not
    reuse the paths of the one-rank run): (process, record or None)."""
    out = tmp_path / f"{scene}-{ranks}.json"
    cmd = [sys.executable, "-m", "fem_vs_lattice", "run", scene, "--solver", "lattice",
           "--np", str(ranks), "--json", str(out)]
    for s in sets:
        cmd += ["--set", s]
    env = dict(os.environ, FEM_VS_LATTICE_RUNS=str(tmp_path / f"runs-{scene}-{ranks}"))
    proc = _command(cmd, env=env)
    return proc, (json.loads(out.read_text()) if out.exists() else None)


def _on_two_ranks(tmp_path, script, *args):
    """`script` (Python source) run by mpiexec on 2 ranks; the process."""
    path = tmp_path / "script.py"
    path.write_text(script)
    return _command([mpiexec_path(), "-n", "2", sys.executable, str(path), *map(str, args)])


@needs_two_cores
def test_uniaxial_on_two_ranks_is_the_one_rank_patch_test(tmp_path):
    sets = ("L=8", "H=4", "stretch=1.25")
    _, one = _run(tmp_path, "uniaxial", 1, *sets)
    proc, two = _run(tmp_path, "uniaxial", 2, *sets)
    assert proc.returncode == 0, proc.stderr
    assert two["mpi_ranks"] == 2 and two["size"]["atoms"] == one["size"]["atoms"] == 45
    exact = uniaxial_plane_strain(2.0, 40.0, 1.25)
    for key in ("lateral_stretch", "nominal_stress"):
        # both at the minimiser's tolerance (max force 1e-10) of the exact affine state
        assert two["result"][key] == pytest.approx(one["result"][key], rel=1e-9, abs=1e-9)
        assert two["result"][key] == pytest.approx(exact[key], rel=1e-8)
    # rank 0 alone prints: one record on stdout
    assert proc.stdout.count('"mpi_ranks"') == 1


@needs_two_cores
def test_a_lammps_error_ends_all_ranks_with_its_message(tmp_path):
    # stretch 0.05 from the volume-preserving guess inverts an element during the minimisation
    proc, record = _run(tmp_path, "uniaxial", 2, "stretch=0.05")
    assert proc.returncode != 0 and record is None
    assert "inverted" in proc.stderr


def test_rank_count_outside_the_cores_is_refused():
    for bad in (0, -1, available_cores() + 1):
        with pytest.raises(SceneError, match=r"--np must be a whole number of MPI ranks from 1 to"):
            check_ranks(bad)
    assert check_ranks(1) == 1


@needs_two_cores
def test_wrinkle_on_two_ranks_matches_one_rank(tmp_path):
    # the Newton path through the onset: its descent from the saddle along the critical mode
    # once hung two ranks (each moved along its own ARPACK eigenvector)
    sets = ("L=84", "lattice_H=20", "strain_max=0.03", "strain_step=0.004")
    _, one = _run(tmp_path, "wrinkle", 1, *sets)
    proc, two = _run(tmp_path, "wrinkle", 2, *sets)
    assert proc.returncode == 0, proc.stderr
    a, b = one["result"], two["result"]
    # the onset comes from the Hessian (numpy) of the same flat state: identical
    assert b["critical_strain"] == a["critical_strain"] and b["n_waves"] == a["n_waves"] == 2
    # states minimised to max force 1e-6 (ftol): the wrinkles' harmonic equal well below the
    # seed (0.01). Their phase along the periodic cell is neutral, and the ranks' round-off may
    # leave it elsewhere: half the peak-to-valley height of the N sampled surface atoms then
    # differs by up to 1 - cos(pi n / N) of itself, the harmonic does not
    n, profiles_a, profiles_b = a["n_waves"], a["surface_profiles"], b["surface_profiles"]
    assert profiles_b["strain"] == profiles_a["strain"] and len(profiles_a["strain"]) >= 1
    for ya, yb in zip(profiles_a["y"], profiles_b["y"]):
        ya, yb = np.asarray(ya), np.asarray(yb)
        harmonic_a, harmonic_b = (2.0 * abs(np.fft.rfft(y)[n]) / len(y) for y in (ya, yb))
        assert abs(harmonic_a - harmonic_b) < 1e-4
    amp_a = np.array(a["amplitude_curve"]["amplitude"])
    amp_b = np.array(b["amplitude_curve"]["amplitude"])
    assert amp_a[-1] > 0.5 and harmonic_a > 0.5
    sampling = 1.0 - np.cos(np.pi * n / len(ya))
    assert np.all(np.abs(amp_a - amp_b) <= sampling * np.maximum(amp_a, amp_b) + 1e-4)
    # the onset is A^2 fitted linearly against the strain and extrapolated to A = 0: amplitudes
    # apart by the sampling bound above move it by up to 2 x sampling x (last strain - onset)
    onset_a, onset_b = a["critical_strain_from_amplitude"], b["critical_strain_from_amplitude"]
    last = max(a["amplitude_curve"]["strain"])
    assert abs(onset_b - onset_a) <= 2.0 * sampling * (last - onset_a) + 1e-9


def _assert_same_path(a, b):
    """Two records of one indentation path: the same steps (depths to 1e-3: the adaptive step
    lengths follow the forces), forces at the minimiser's tolerance (1e-5 per component, summed
    over the atoms in contact; measured: 1e-9 on the small cells, 2e-3 on the 46 x 24 block)."""
    assert np.allclose(b["curve"]["depth"], a["curve"]["depth"], atol=1e-3)
    assert np.allclose(b["curve"]["force"], a["curve"]["force"], atol=1e-2)
    assert b["pull_off_force"] == pytest.approx(a["pull_off_force"], rel=1e-5)


@needs_two_cores
@pytest.mark.parametrize("sets", [
    pytest.param(("R=6", "L=30", "H=12", "initial_gap=3", "max_depth=1.5", "ftol=1e-5"), id="R6-30x12"),
    pytest.param(("R=20", "L=46", "H=24", "max_depth=4.5", "ftol=1e-5"), id="R20-46x24",
                 marks=pytest.mark.slow),
])
def test_jkr_on_two_ranks_matches_one_rank(tmp_path, sets):
    _, one = _run(tmp_path, "jkr", 1, *sets)
    proc, two = _run(tmp_path, "jkr", 2, *sets)
    assert proc.returncode == 0, proc.stderr
    a, b = one["result"], two["result"]
    assert one["size"]["accepted_steps"] == two["size"]["accepted_steps"]
    _assert_same_path(a, b)
    assert b["pull_off_contact_radius"] == pytest.approx(a["pull_off_contact_radius"], abs=1e-4)
    # the lattice's JKR: Eq. 5 with the predicted gamma to +4.5 % (R = 6), +6.6 % (R = 20)
    assert b["pull_off_force"] == pytest.approx(b["eq5_pull_off_force"], rel=0.1)


@needs_two_cores
def test_pulloff_of_a_flat_bilayer_on_two_ranks_matches_one_rank(tmp_path):
    # a one-row film twice as stiff as the substrate: the body is the substrate (G = 2); no
    # compression (strain 0), so each run follows the flat reference path and only that, in
    # coarse steps (36 of them)
    sets = ("Gf=4", "lam_f=80", "h=1", "L=30", "H=12", "R=6", "strain=0", "initial_gap=3",
            "max_depth=1.5", "eps=0.5", "ftol=1e-5", "min_step=0.04", "force_deviation=0.3")
    # The same path through the pull-in, where the contact is made; from there the solid's slide
    # along the cell (free, as in the published set-up) is a soft mode of a contact a few atoms
    # wide, and the pull-in's descent leaves the two decompositions' states apart along it by
    # their round-off: their later steps, branches and pull-offs part (measured 8.868 on one
    # rank, 8.590 on two, Eq. 5 8.954). Both still find JKR's pull-off.
    _, one = _run(tmp_path, "pulloff", 1, *sets)
    proc, two = _run(tmp_path, "pulloff", 2, *sets)
    assert proc.returncode == 0, proc.stderr
    a, b = one["result"], two["result"]
    assert not two["size"]["flat"]["path_from_cache"]
    fa, fb = a["flat"], b["flat"]
    pull_in = next(j for j in fa["force_jumps"] if j["n_contacts_after"] > j["n_contacts_before"])
    k = fa["curve"]["depth"].index(pull_in["depth"]) + 1
    assert k >= 5 and pull_in["size"] < -1.0
    assert fb["curve"]["depth"][:k] == pytest.approx(fa["curve"]["depth"][:k], abs=1e-12)
    assert fb["curve"]["force"][:k] == pytest.approx(fa["curve"]["force"][:k], rel=1e-5)
    gamma = lattice_adhesion_law(0.5, 1.5, 6.0).gamma
    for r in (a, b):
        assert r["pull_off_force"] == pytest.approx(jkr_pull_off_force(2.0, 6.0, gamma), rel=0.05)


_GATHER_SCRIPT = """
import json, sys
import numpy as np
from lattice import mpi_world
from lattice.builders import Material, block
from lattice.engine import LatticeSession

lat = block(12, 6, Material(2.0, 40.0))
x = lat.positions + 0.05 * np.random.default_rng(mpi_world.rank()).standard_normal(lat.positions.shape)
with LatticeSession(lat) as s:
    s.set_positions(x)  # rank 0's positions are the ones set (each rank drew its own)
    got, forces = s.positions(), s.forces()
    s.write_dump(sys.argv[1])
if mpi_world.rank() == 0:
    frame = np.loadtxt(sys.argv[1], skiprows=9)
    json.dump({"set_is_rank0": bool(np.allclose(got, x, atol=1e-12)),
               "dump_atoms": len(frame), "atoms": lat.n_atoms,
               "dump_x": bool(np.allclose(frame[:, 2:4], got, atol=1e-4)),
               "dump_f": bool(np.allclose(frame[:, 4:6], forces, atol=1e-4)),
               "max_force": float(np.abs(forces).max())}, open(sys.argv[2], "w"))
"""


@needs_two_cores
def test_per_atom_data_and_dumps_hold_every_rank_s_atoms(tmp_path):
    out = tmp_path / "out.json"
    proc = _on_two_ranks(tmp_path, _GATHER_SCRIPT, tmp_path / "state.dump", out)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(out.read_text())
    assert r["dump_atoms"] == r["atoms"] == 91
    assert r["set_is_rank0"] and r["dump_x"] and r["dump_f"]
    assert r["max_force"] > 0.01  # a perturbed state: forces are not trivially zero


_ONE_MPI_SCRIPT = """
import json, sys
from lattice import mpi_world
from lattice.lammps_library import new_lammps

rank = mpi_world.rank()  # MPI initialised by mpi_world, before any LAMMPS instance
lmp = new_lammps()
from mpi4py import MPI
libraries = sorted({line.split()[-1] for line in open("/proc/self/maps") if "libmpi" in line})
json.dump({"libraries": libraries, "rank": rank, "lammps_rank": lmp.extract_setting("world_rank"),
           "lammps_size": lmp.extract_setting("world_size"),
           "identical": MPI.Comm.Compare(lmp.get_mpi_comm(), MPI.COMM_WORLD) == MPI.IDENT,
           "token": mpi_world.bcast_object(f"rank {rank}")},
          open(f"{sys.argv[1]}-{rank}.json", "w"))
lmp.close()
"""


@needs_two_cores
def test_mpi4py_and_lammps_share_one_mpi_world(tmp_path):
    proc = _on_two_ranks(tmp_path, _ONE_MPI_SCRIPT, tmp_path / "rank")
    assert proc.returncode == 0, proc.stderr
    for k in (0, 1):
        r = json.loads((tmp_path / f"rank-{k}.json").read_text())
        assert len(r["libraries"]) == 1 and r["libraries"][0].endswith("libmpi.so.12")
        assert r["rank"] == r["lammps_rank"] == k and r["lammps_size"] == 2 and r["identical"]
        assert r["token"] == "rank 0"


_LAST_WRITER_SCRIPT = """
import sys, time
from lattice import mpi_world

if mpi_world.rank() == 0:
    time.sleep(1.0)  # rank 1 has long left its script by now
    open(sys.argv[1], "w").write(str(mpi_world.size()))
"""


@needs_two_cores
def test_rank_zero_writes_its_output_after_the_other_ranks_have_finished(tmp_path):
    # a rank leaving without MPI_Finalize makes hydra kill the others (SIGKILL, exit code 9)
    out = tmp_path / "out.txt"
    proc = _on_two_ranks(tmp_path, _LAST_WRITER_SCRIPT, out)
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == "2"


_ONE_RANK_FAILS_SCRIPT = """
import numpy as np
from lattice import mpi_world

if mpi_world.rank() == 1:
    raise RuntimeError("rank 1 fails alone")
mpi_world.bcast_array(np.zeros(3))  # rank 0 waits here for rank 1
"""


@needs_two_cores
def test_an_uncaught_exception_on_one_rank_ends_every_rank(tmp_path):
    proc = _on_two_ranks(tmp_path, _ONE_RANK_FAILS_SCRIPT)
    assert proc.returncode != 0
    assert "rank 1 fails alone" in proc.stderr + proc.stdout


_INVERTED_SCRIPT = """
import json, sys
from lattice import mpi_world
from lattice.builders import Material, block
from lattice.engine import LatticeError, LatticeSession

lat = block(12, 6, Material(2.0, 40.0))
folded = lat.positions.copy()
folded[3 * 13 + 9, 0] += 3.0  # atom (9, 3), on rank 1's half, pushed past its right neighbours
with LatticeSession(lat) as s:
    try:
        s.set_positions(folded)
        message = None
    except LatticeError as exc:
        message = str(exc)
    s.set_positions(lat.positions)  # the next evaluation, on every rank
    energy = s.energy()
json.dump({"message": message, "energy": energy},
          open(f"{sys.argv[1]}-{mpi_world.rank()}.json", "w"))
"""


@needs_two_cores
def test_an_inverted_element_is_an_error_on_every_rank_and_the_session_goes_on(tmp_path):
    # the rank holding the element tells the others: a caller that catches the error (Newton's
    # trial steps take it as infinite energy) goes on on every rank, none waits for the others
    proc = _on_two_ranks(tmp_path, _INVERTED_SCRIPT, tmp_path / "rank")
    assert proc.returncode == 0, proc.stderr
    r0, r1 = (json.loads((tmp_path / f"rank-{k}.json").read_text()) for k in (0, 1))
    assert r0["message"] == r1["message"] and "non-positive area" in r0["message"]
    assert "49" in re.search(r"element with atoms (\d+) (\d+) (\d+) (\d+)", r0["message"]).groups()
    assert r0["energy"] == r1["energy"] and abs(r0["energy"]) < 1e-10  # the reference state


_DIVERGENT_NUMERICS_SCRIPT = """
import json, sys
import numpy as np
import scipy.sparse.linalg as spla
from lattice import mpi_world
from lattice.newton_min import newton_minimize
from lattice.wrinkle import BilayerCompression

# each rank's own linear algebra, as it may differ: ARPACK's eigenvector of one sign on rank 0
# and of the other on rank 1; on rank 1 solutions off by round-off
eigsh, splu = spla.eigsh, spla.splu
sign = 1.0 if mpi_world.rank() == 0 else -1.0


def eigsh_of_this_ranks_sign(*args, **kwargs):
    values, vectors = eigsh(*args, **kwargs)
    largest = vectors[np.argmax(np.abs(vectors), axis=0), np.arange(vectors.shape[1])]
    return values, vectors * sign * np.sign(largest)


class RoundedDifferently:
    def __init__(self, lu):
        self.lu = lu

    def __getattr__(self, name):
        return getattr(self.lu, name)

    def solve(self, r):
        return self.lu.solve(r) * (1.0 + 1e-12 * mpi_world.rank())


spla.eigsh = eigsh_of_this_ranks_sign
spla.splu = lambda *args, **kwargs: RoundedDifferently(splu(*args, **kwargs))

with BilayerCompression(2.0, 40.0, 200.0, 4000.0, 2, 42, 12, force_tolerance=1e-6) as cell:
    e_c, _ = cell.critical_strain()
    strain = 1.2 * e_c
    cell.change_box(strain)
    cell.session.set_positions(cell.flat_state(strain))  # past onset the flat state is a saddle
    flat_energy = cell.session.energy()
    stats = newton_minimize(cell.session, cell.lattice, cell._free_dofs(), cell.box_length(), 1e-6)
    _, _, y = cell.surface()
    out = dict(converged=stats.converged, iterations=stats.iterations,
               evaluations=stats.force_evaluations, factorizations=stats.factorizations,
               bends=stats.negative_curvature_steps, max_force=stats.max_force,
               energy_drop=flat_energy - cell.session.energy(),
               amplitude=float(0.5 * (y.max() - y.min())))
json.dump(out, open(f"{sys.argv[1]}-{mpi_world.rank()}.json", "w"))
"""


@needs_two_cores
def test_newton_takes_rank_zeros_branches_where_the_ranks_linear_algebra_differs(tmp_path):
    # from the flat saddle Newton leaves along the lowest mode (ARPACK) and shifts the Hessian
    # until its inertia is positive: were each rank to follow its own mode and inertia, they
    # would move to different states and wait in different collective calls
    proc = _on_two_ranks(tmp_path, _DIVERGENT_NUMERICS_SCRIPT, tmp_path / "rank")
    assert proc.returncode == 0, proc.stderr
    r0, r1 = (json.loads((tmp_path / f"rank-{k}.json").read_text()) for k in (0, 1))
    assert r0 == r1
    # a minimum: the wrinkled state below the saddle (amplitude ~ sqrt(strain - onset) of
    # order one here: measured 1.01 at 1.2 x onset)
    assert r0["converged"] and r0["max_force"] <= 1e-6 and r0["bends"] > 0
    assert r0["energy_drop"] > 0.1 and 0.5 < r0["amplitude"] < 2.0


@needs_two_cores
def test_a_terminated_two_rank_run_ends_its_ranks_too(tmp_path):
    """SIGTERM to the command that relaunched itself on two ranks: one line, exit 130, and
    neither mpiexec nor a rank left running (they run in a process group the command ends)."""
    out = tmp_path / "wrinkle-2.json"
    cmd = [sys.executable, "-m", "fem_vs_lattice", "run", "wrinkle", "--solver", "lattice", "--np", "2",
           "--set", "L=84", "--set", "lattice_H=20", "--set", "strain_max=0.2", "--set", "strain_step=0.002",
           "--json", str(out)]
    env = {**os.environ, "FEM_VS_LATTICE_RUNS": str(tmp_path / "runs")}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)
    try:
        deadline = time.time() + 240
        while time.time() < deadline:            # the ranks are computing: a strain was reached
            if "wrinkle/lattice: strain" in proc.stderr.readline():
                break
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err[-2000:]
    assert err.strip().splitlines()[-1].startswith("fem-vs-lattice: interrupted")
    time.sleep(1.0)
    left = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
    assert left == [] and not out.exists()
