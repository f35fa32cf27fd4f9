"""The numpy Hessian used for the lattice's bifurcation analysis is the Hessian of the energy
LAMMPS computes."""
import numpy as np
import pytest

from lattice.builders import Material, bilayer
from lattice.engine import LatticeSession
from lattice.hessian import energy_and_forces, stiffness_matrix


@pytest.fixture(scope="module")
def perturbed():
    lat = bilayer(5, 3, 2, Material(2.0, 40.0), Material(200.0, 4000.0), periodic_x=True)
    rng = np.random.default_rng(11)
    return lat, lat.positions + 0.08 * rng.standard_normal(lat.positions.shape)


def test_numpy_energy_and_forces_equal_lammps(perturbed):
    lat, x = perturbed
    energy, forces = energy_and_forces(lat, x)
    with LatticeSession(lat) as s:
        s.set_positions(x)
        assert s.energy() == pytest.approx(energy, rel=1e-11)
        assert np.allclose(s.forces(), forces, rtol=0, atol=1e-9 * np.abs(forces).max())


def test_stiffness_is_the_derivative_of_the_forces(perturbed):
    lat, x = perturbed
    K = stiffness_matrix(lat, x).toarray()
    h = 1e-6
    K_fd = np.empty_like(K)
    for k in range(x.size):
        d = np.zeros(x.size)
        d[k] = h
        d = d.reshape(x.shape)
        K_fd[:, k] = -(energy_and_forces(lat, x + d)[1] - energy_and_forces(lat, x - d)[1]).ravel() / (2 * h)
    assert np.abs(K - K_fd).max() < 1e-7 * np.abs(K).max()
    assert np.abs(K - K.T).max() < 1e-10 * np.abs(K).max()
