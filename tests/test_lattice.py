"""The lattice model: builders follow PHYSICS.md's table, and the LAMMPS lattice is exact for
affine deformation (U = W(F) A for every element)."""
import numpy as np
import pytest

from fem_vs_lattice.physics.references import neo_hookean_energy_density, uniaxial_plane_strain
from lattice.builders import Material, bilayer, block, indenter_arc
from lattice.engine import LatticeSession
from lattice.uniaxial import stretch_block

SUBSTRATE, FILM = Material(2.0, 40.0), Material(200.0, 4000.0)


def _random_F(rng):
    while True:
        F = np.eye(2) + 0.4 * rng.standard_normal((2, 2))
        if np.linalg.det(F) > 0.3:
            return F


def test_bond_stiffnesses_follow_the_physics_table():
    lat = bilayer(6, 3, 2, SUBSTRATE, FILM, periodic_x=True)
    # substrate outer edge G/12, substrate diag/interior G/6, film outer G/12,
    # interface (k2f + k2s)/2 = (Gf + Gs)/12, film diag/interior Gf/6
    assert np.allclose(lat.bond_K, [2 / 12, 2 / 6, 200 / 12, 202 / 12, 200 / 6])
    ncol, rows = 6, 5
    n_edges = ncol * (rows + 1) + ncol * rows  # periodic: horizontal + vertical
    assert len(lat.bonds) == 2 * ncol * rows + n_edges
    # each bond joins two distinct atoms one spacing (edge) or sqrt 2 (diagonal) apart
    d = lat.positions[lat.bonds[:, 1]] - lat.positions[lat.bonds[:, 0]]
    d[:, 0] -= ncol * np.round(d[:, 0] / ncol)
    assert set(np.round(np.hypot(*d.T) ** 2, 12)) == {1.0, 2.0}


def test_improper_atoms_are_in_the_published_order():
    lat = block(3, 2, SUBSTRATE)
    x = lat.positions[lat.elements]  # (e, 4, 2): bottom-left, top-right, top-left, bottom-right
    a, b = x[:, 0] - x[:, 1], x[:, 3] - x[:, 2]
    area = 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    assert np.allclose(area, 1.0)
    assert np.allclose(x[:, 1] - x[:, 0], [1, 1]) and np.allclose(x[:, 2] - x[:, 0], [0, 1])


def test_million_atom_bilayer_builds_with_numpy():
    lat = bilayer(1000, 996, 4, SUBSTRATE, FILM)
    assert lat.n_atoms == 1000 * 1001
    assert len(lat.elements) == 1000 * 1000


def test_indenter_arc_is_spaced_one_and_kept_near_the_contact():
    arc = indenter_arc(200.0, (0.0, 206.0), reach=50.0)
    order = np.argsort(np.arctan2(arc[:, 0], -(arc[:, 1] - 206.0)))
    steps = np.hypot(*np.diff(arc[order], axis=0).T)
    assert np.allclose(steps, 2 * 200 * np.sin(0.5 / 200))  # chord of arc length 1
    assert arc[:, 1].min() == pytest.approx(6.0)
    assert arc[:, 1].max() <= 6.0 + 50.0


@pytest.mark.parametrize("G, lam", [(2.0, 40.0), (1.0, 1.0), (3.0, 3e4)])
def test_lattice_energy_is_exact_for_affine_deformation(G, lam):
    rng = np.random.default_rng(7)
    lat = block(5, 4, Material(G, lam))
    with LatticeSession(lat) as s:
        for _ in range(3):
            F = _random_F(rng)
            s.set_positions(lat.positions @ F.T)
            expected = neo_hookean_energy_density(F, G, lam) * 20.0
            assert s.energy() == pytest.approx(expected, rel=1e-10, abs=1e-12)


def test_bilayer_energy_is_exact_for_affine_deformation():
    rng = np.random.default_rng(3)
    lat = bilayer(5, 3, 2, SUBSTRATE, FILM, periodic_x=False)
    F = _random_F(rng)
    with LatticeSession(lat) as s:
        s.set_positions(lat.positions @ F.T)
        expected = 15 * neo_hookean_energy_density(F, 2, 40) + 10 * neo_hookean_energy_density(F, 200, 4000)
        assert s.energy() == pytest.approx(expected, rel=1e-10)


def test_reference_state_is_stress_free():
    lat = bilayer(6, 3, 2, SUBSTRATE, FILM, periodic_x=True)
    with LatticeSession(lat) as s:
        assert np.abs(s.forces()).max() < 1e-12
        assert abs(s.energy()) < 1e-10


@pytest.mark.parametrize("stretch", [0.7, 1.3])
def test_uniaxial_matches_the_plane_strain_solution(stretch):
    out = stretch_block(2.0, 40.0, 10, 10, stretch, force_tolerance=1e-10)
    exact = uniaxial_plane_strain(2.0, 40.0, stretch)
    for key in ("lateral_stretch", "nominal_stress"):
        assert out[key] == pytest.approx(exact[key], rel=1e-6), key


def test_bad_material_and_sizes_are_refused():
    with pytest.raises(ValueError, match="shear modulus G must be positive"):
        Material(-1.0, 40.0)
    with pytest.raises(ValueError, match="lam must be positive"):
        Material(2.0, 0.0)
    with pytest.raises(ValueError, match="whole number of lattice spacings"):
        stretch_block(2.0, 40.0, 10.5, 8, 1.1)
    with pytest.raises(ValueError, match="nx must be an integer >= 3"):
        block(2, 2, SUBSTRATE, periodic_x=True)
