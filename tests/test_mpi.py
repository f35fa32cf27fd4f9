"""`run --np N`: LAMMPS on N MPI ranks of the mpich wheel gives the numbers of one rank."""
import json
import subprocess
import sys

import numpy as np
import pytest

from fem_vs_lattice.mpi_launch import available_cores, check_ranks
from fem_vs_lattice.physics.references import uniaxial_plane_strain
from fem_vs_lattice.scenes.base import SceneError

needs_two_cores = pytest.mark.skipif(available_cores() < 2, reason="needs 2 cores for 2 MPI ranks")


def _run(tmp_path, scene, ranks, *sets):
    out = tmp_path / f"{scene}-{ranks}.json"
    cmd = [sys.executable, "-m", "fem_vs_lattice", "run", scene, "--solver", "lattice",
           "--np", str(ranks), "--json", str(out)]
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    return proc, (json.loads(out.read_text()) if out.exists() else None)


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
def test_an_error_on_one_rank_ends_all_ranks_with_lammps_message(tmp_path):
    # stretch 0.05 from the volume-preserving guess inverts an element during the minimisation
    proc, record = _run(tmp_path, "uniaxial", 2, "stretch=0.05")
    assert proc.returncode != 0 and record is None
    assert "inverted" in proc.stderr


def test_rank_count_outside_the_cores_is_refused():
    for bad in (0, -1, available_cores() + 1):
        with pytest.raises(SceneError, match=r"--np must be a whole number of MPI ranks from 1 to"):
            check_ranks(bad)
    assert check_ranks(1) == 1


@pytest.mark.slow
@needs_two_cores
def test_wrinkle_on_two_ranks_matches_one_rank(tmp_path):
    sets = ("L=84", "lattice_H=20", "strain_max=0.03", "strain_step=0.004")
    _, one = _run(tmp_path, "wrinkle", 1, *sets)
    proc, two = _run(tmp_path, "wrinkle", 2, *sets)
    assert proc.returncode == 0, proc.stderr
    a, b = one["result"], two["result"]
    # the onset comes from the Hessian (numpy) of the same flat state: identical
    assert b["critical_strain"] == a["critical_strain"] and b["n_waves"] == a["n_waves"] == 2
    # amplitudes of states minimised to max force 1e-6 (ftol): equal well below the seed (0.01)
    amp_a = np.array(a["amplitude_curve"]["amplitude"])
    amp_b = np.array(b["amplitude_curve"]["amplitude"])
    assert amp_a[-1] > 0.5
    assert np.abs(amp_a - amp_b).max() < 1e-3
    assert b["critical_strain_from_amplitude"] == pytest.approx(a["critical_strain_from_amplitude"],
                                                                abs=1e-6)


@pytest.mark.slow
@needs_two_cores
def test_jkr_on_two_ranks_matches_one_rank(tmp_path):
    sets = ("R=20", "L=46", "H=24", "max_depth=4.5", "ftol=1e-5")
    _, one = _run(tmp_path, "jkr", 1, *sets)
    proc, two = _run(tmp_path, "jkr", 2, *sets)
    assert proc.returncode == 0, proc.stderr
    a, b = one["result"], two["result"]
    # the same path (steps; depths to 1e-4: the adaptive step lengths follow the forces), forces
    # at the minimiser's tolerance (1e-5 per component, summed over the atoms in contact;
    # measured: 2e-3 at most, pull-off force to 2e-6 of 14.26)
    assert one["size"]["accepted_steps"] == two["size"]["accepted_steps"]
    assert np.allclose(b["curve"]["depth"], a["curve"]["depth"], atol=1e-3)
    assert b["pull_off_force"] > 10.0
    assert b["pull_off_force"] == pytest.approx(a["pull_off_force"], rel=1e-5)
    assert b["pull_off_contact_radius"] == pytest.approx(a["pull_off_contact_radius"], abs=1e-4)
    assert np.allclose(b["curve"]["force"], a["curve"]["force"], atol=1e-2)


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
    from fem_vs_lattice.mpi_launch import mpiexec_path

    script = tmp_path / "gather.py"
    script.write_text(_GATHER_SCRIPT)
    out = tmp_path / "out.json"
    proc = subprocess.run([mpiexec_path(), "-n", "2", sys.executable, str(script),
                           str(tmp_path / "state.dump"), str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(out.read_text())
    assert r["dump_atoms"] == r["atoms"] == 91
    assert r["set_is_rank0"] and r["dump_x"] and r["dump_f"]
    assert r["max_force"] > 0.01  # a perturbed state: forces are not trivially zero
