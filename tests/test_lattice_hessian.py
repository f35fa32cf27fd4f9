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


def test_lattice_plus_pair_hessian_is_the_derivative_of_lammps_forces_under_an_indenter():
    """The Newton relaxation's full Hessian (lattice + the closed-form indenter L-J blocks)
    against central differences of LAMMPS's total forces, atom by atom, on a perturbed block
    with the indenter 1.8 above the surface; and the pair blocks alone against differences of
    LAMMPS's forces under a rigid translation of the solid (which leaves the lattice's own
    forces unchanged), on every atom in reach."""
    from lattice.indent import IndentationSession
    from lattice.relax import pair_hessian

    with IndentationSession(2.0, 40.0, 10.0, 0.5, 1.5, 6.0, 40, 20, max_depth=6.0) as s:
        s.move_indenter(-4.2)
        x = s.positions()
        x[s.solid] += 0.05 * np.random.default_rng(5).standard_normal((len(s.solid), 2))
        ses = s.session
        ses.set_positions(x)
        in_reach = s.relaxation.in_reach
        K_pair = pair_hessian(x, in_reach, s.model.indenter, s.eps, s.sigma, s.rc)
        K = (stiffness_matrix(ses.lattice, x) + K_pair).toarray()
        free = ses.free_dofs()
        # the surface atoms nearest below the indenter's lowest particle
        lowest = x[s.model.indenter[np.argmin(x[s.model.indenter, 1])]]
        near = in_reach[np.argsort(np.hypot(*(x[in_reach] - lowest).T))[:3]]
        assert np.abs(K_pair.diagonal()[2 * near + 1]).max() > 1.0   # the pairs matter here
        h = 1e-6
        for k in (2 * near[:, None] + np.arange(2)).ravel():
            d = np.zeros(x.size)
            d[k] = h
            d = d.reshape(x.shape)
            ses.set_positions(x + d)
            plus = ses.last_forces().ravel()
            ses.set_positions(x - d)
            column = -(plus - ses.last_forces().ravel()) / (2 * h)
            assert np.abs(column[free] - K[free, k]).max() < 1e-6 * np.abs(K[free, k]).max()
        pairs = K_pair.toarray()
        for axis in (0, 1):
            moved = []
            for sign in (1.0, -1.0):
                y = x.copy()
                y[s.solid, axis] += sign * h
                ses.set_positions(y)
                moved.append(ses.last_forces()[in_reach])
            column = -(moved[0] - moved[1]) / (2 * h)     # d f_i / d(translation) = -H_i e_axis
            blocks = pairs[2 * in_reach[:, None] + np.arange(2), 2 * in_reach[:, None] + axis]
            assert np.abs(column - blocks).max() < 1e-6 * np.abs(blocks).max()
