"""The adhesion law is the lattice's own interaction, and the JKR references are self-consistent."""
import numpy as np
import pytest

from fem_vs_lattice.physics.adhesion import (
    continuum_adhesion_law, cylinder_interaction, discrete_exact_energy, gap_to_cylinder,
    lattice_adhesion_law, lj_cut_energy,
)
from fem_vs_lattice.physics.references import (
    fit_jkr_gamma, jkr_force, jkr_pull_off_contact_radius, jkr_pull_off_force,
    wrinkle_onset_strain, wrinkle_wavelength,
)

EPS, SIGMA, RC = 0.5, 1.5, 6.0
N_INDENTER = 41


def brute_force_per_length(gap, registry, shifted=True):
    return discrete_exact_energy(gap, registry, EPS, SIGMA, RC, n_indenter=N_INDENTER,
                                 shifted=shifted) / N_INDENTER


def brute_force_registry_average(gap, shifted=True, nodes=24):
    """Average over s in [0, 1) of the brute-force energy, by Gauss-Legendre on each piece
    between the registries where some pair crosses rc (there the integrand jumps or kinks)."""
    d = gap + np.arange(int(np.ceil(RC)) + 1)
    L = np.sqrt(RC**2 - d[d < RC] ** 2)
    breaks = np.unique(np.concatenate([[0.0, 1.0], L % 1.0, (-L) % 1.0]))
    x, w = np.polynomial.legendre.leggauss(nodes)
    total = 0.0
    for lo, hi in zip(breaks[:-1], breaks[1:]):
        s = lo + (hi - lo) * (x + 1) / 2
        total += (hi - lo) / 2 * sum(wi * brute_force_per_length(gap, si, shifted) for si, wi in zip(s, w))
    return total


GAPS = [0.9, 1.3, 1.58, 2.0, 2.7, 4.4, 5.5]


@pytest.mark.parametrize("gap", GAPS)
def test_registry_averaged_law_is_the_brute_force_lattice_energy(gap):
    law = lattice_adhesion_law(EPS, SIGMA, RC)
    expected = brute_force_registry_average(gap)
    assert law.energy(gap) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # and LAMMPS's own (unshifted) energy, with the V(rc) N term
    expected_lammps = brute_force_registry_average(gap, shifted=False)
    assert law.lammps_energy(gap) == pytest.approx(expected_lammps, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("registry", [0.0, 0.17, 0.5, 0.83])
@pytest.mark.parametrize("gap", [1.0, 1.58, 3.3])
def test_fixed_registry_law_is_the_brute_force_lattice_energy(gap, registry):
    law = lattice_adhesion_law(EPS, SIGMA, RC, registry=registry)
    assert law.energy(gap) == pytest.approx(brute_force_per_length(gap, registry), rel=1e-12)
    assert law.lammps_energy(gap) == pytest.approx(
        brute_force_per_length(gap, registry, shifted=False), rel=1e-12)


def test_fixed_registry_traction_is_the_lammps_pair_force():
    """traction = total y force of the solid on one indenter particle, -V'(r) summed."""
    gap, s = 1.4, 0.3
    law = lattice_adhesion_law(EPS, SIGMA, RC, registry=s)
    h = 1e-6
    fd = -(brute_force_per_length(gap + h, s) - brute_force_per_length(gap - h, s)) / (2 * h)
    assert law.traction(gap) == pytest.approx(fd, rel=1e-7)


def test_gamma_positive_and_equilibrium_gap_in_range():
    law = lattice_adhesion_law(EPS, SIGMA, RC)
    assert law.gamma == pytest.approx(1.67959, abs=1e-5)
    assert law.gamma_lammps_energy == pytest.approx(1.70117, abs=1e-5)
    assert 0.8 * SIGMA * 2 ** (1 / 6) < law.equilibrium_gap < 1.5 * SIGMA
    assert law.equilibrium_gap == pytest.approx(1.57954, abs=1e-5)
    assert law.traction(law.equilibrium_gap) == pytest.approx(0.0, abs=1e-8)
    assert law.energy(law.equilibrium_gap) == pytest.approx(-law.gamma, abs=1e-14)


def test_registry_matters_at_contact_and_the_average_is_in_between():
    on_top = lattice_adhesion_law(EPS, SIGMA, RC, registry=0.0)
    hollow = lattice_adhesion_law(EPS, SIGMA, RC, registry=0.5)
    mean = lattice_adhesion_law(EPS, SIGMA, RC)
    assert on_top.gamma == pytest.approx(1.64041, abs=1e-5)
    assert hollow.gamma == pytest.approx(1.72558, abs=1e-5)
    assert on_top.gamma < mean.gamma < hollow.gamma
    # at contact the registry moves phi by +-2.5 %; one spacing further out it is nearly gone
    # (corrugation ~ exp(-2 pi g); what is left is pairs crossing the cutoff, ~1e-3 relative)
    g_eq = mean.equilibrium_gap
    assert abs(on_top.energy(g_eq) - hollow.energy(g_eq)) > 0.04 * mean.gamma
    assert abs(on_top.energy(2.0) - hollow.energy(2.0)) < 1e-3 * abs(mean.energy(2.0))


def test_gamma_is_linear_in_eps():
    base = lattice_adhesion_law(EPS, SIGMA, RC)
    for eps in (0.1, 1.0, 2.0):
        law = lattice_adhesion_law(eps, SIGMA, RC)
        assert law.gamma == pytest.approx(base.gamma * eps / EPS, rel=1e-10)
        assert law.equilibrium_gap == pytest.approx(base.equilibrium_gap, abs=1e-7)


@pytest.mark.parametrize("make", [lambda: lattice_adhesion_law(EPS, SIGMA, RC),
                                  lambda: lattice_adhesion_law(EPS, SIGMA, RC, registry=0.0),
                                  lambda: continuum_adhesion_law(EPS, SIGMA, RC)])
def test_derivatives_match_finite_differences(make):
    law = make()
    # away from the gaps where a pair / row reaches rc (kinks, regularised stiffness)
    g = np.array([0.8, 1.1, 1.45, 1.6, 1.9, 2.3, 3.4, 4.6, 5.5, 5.8])
    h = 1e-5
    fd_traction = -(law.energy(g + h) - law.energy(g - h)) / (2 * h)
    fd_stiffness = -(law.traction(g + h) - law.traction(g - h)) / (2 * h)
    scale = np.abs(law.traction(g)) + 1e-3
    np.testing.assert_allclose(law.traction(g), fd_traction, rtol=1e-6, atol=1e-6 * scale.max())
    np.testing.assert_allclose(law.stiffness(g), fd_stiffness, rtol=1e-5, atol=1e-5)


def test_law_vanishes_beyond_the_cutoff_and_is_continuous_into_it():
    law = lattice_adhesion_law(EPS, SIGMA, RC)
    g = np.array([RC, RC + 0.1, 50.0])
    for f in (law.energy, law.traction, law.stiffness, law.pair_density):
        np.testing.assert_array_equal(f(g), 0.0)
    # registry-averaged shifted energy is C1 at each g = rc - j (no jump in phi or the traction)
    for g0 in RC - np.arange(0, 5):
        if g0 <= law.g_floor:
            continue
        a, b = g0 - 1e-9, g0 + 1e-9
        slope = -law.traction(g0)
        assert abs(law.energy(b) - law.energy(a) - slope * (b - a)) < 1e-13
        assert abs(law.traction(a) - law.traction(b)) < 1e-6


def test_stiffness_is_finite_where_a_row_reaches_the_cutoff():
    law = lattice_adhesion_law(EPS, SIGMA, RC)
    for g0 in [6.0, 5.0, 4.0, 3.0, 2.0, 6.0 - 1e-12]:
        assert np.isfinite(law.stiffness(g0))


def test_small_and_negative_gaps_give_large_finite_repulsion():
    law = lattice_adhesion_law(EPS, SIGMA, RC)
    g = np.linspace(-20.0, law.equilibrium_gap, 40001)
    phi, traction, stiffness = law.evaluate(g)
    assert np.all(np.isfinite(phi)) and np.all(np.isfinite(traction)) and np.all(np.isfinite(stiffness))
    assert np.all(np.diff(phi) < 0)                       # monotone: closer is always costlier
    assert np.all(traction[:-1] > 0)                      # repulsive
    assert law.energy(law.g_floor) > 1e3                  # the floor is deep in the core
    assert law.energy(0.0) > law.energy(law.g_floor) > 0
    # C2 across the floor
    for f in (law.energy, law.traction, law.stiffness):
        assert f(law.g_floor - 1e-9) == pytest.approx(f(law.g_floor + 1e-9), rel=1e-6)


def test_continuum_law_matches_the_untruncated_half_plane_formula():
    """Without cutoff: phi_c(D) = eps pi (63/640 sigma^12 D^-10 - 3/8 sigma^6 D^-4),
    minimum at D^6 = 21/32 sigma^6."""
    law = continuum_adhesion_law(EPS, SIGMA, 200.0)
    D_eq = (21 / 32) ** (1 / 6) * SIGMA
    phi_min = EPS * np.pi * (63 / 640 * SIGMA**12 * D_eq**-10 - 3 / 8 * SIGMA**6 * D_eq**-4)
    assert law.equilibrium_gap == pytest.approx(D_eq, rel=1e-7)
    assert law.gamma == pytest.approx(-phi_min, rel=1e-6)


def test_continuum_boundary_offset_only_shifts_the_gap():
    paper = continuum_adhesion_law(EPS, SIGMA, RC, 0.0)
    half = continuum_adhesion_law(EPS, SIGMA, RC, 0.5)
    assert half.gamma == pytest.approx(paper.gamma, rel=1e-9)
    assert half.equilibrium_gap == pytest.approx(paper.equilibrium_gap + 0.5, abs=1e-7)
    g = np.array([1.0, 1.7, 3.0])
    np.testing.assert_allclose(half.energy(g + 0.5), paper.energy(g), rtol=1e-12)


def test_continuum_gamma_differs_clearly_from_the_lattice():
    lattice = lattice_adhesion_law(EPS, SIGMA, RC)
    continuum = continuum_adhesion_law(EPS, SIGMA, RC)
    assert continuum.gamma == pytest.approx(1.02138, abs=1e-5)
    assert continuum.gamma_lammps_energy == pytest.approx(1.04087, abs=1e-5)
    assert lattice.gamma / continuum.gamma > 1.6


def test_cylinder_gap_and_forces_are_derivatives_of_one_energy():
    law = lattice_adhesion_law(EPS, SIGMA, RC)
    R, center = 200.0, np.array([0.3, 201.4])
    pts = np.array([[0.0, 0.0], [3.0, 0.1], [-12.0, 0.4], [25.0, -0.2]])
    g, n = gap_to_cylinder(pts, center, R)
    np.testing.assert_allclose(g, np.hypot(*(pts - center).T) - R)
    np.testing.assert_allclose(np.hypot(*n.T), 1.0)
    e, f, K = cylinder_interaction(law, pts, center, R)
    h = 1e-6
    for k in range(2):
        dx = np.zeros(2)
        dx[k] = h
        e_p = cylinder_interaction(law, pts + dx, center, R)[0]
        e_m = cylinder_interaction(law, pts - dx, center, R)[0]
        np.testing.assert_allclose(f[:, k], -(e_p - e_m) / (2 * h), rtol=1e-5, atol=1e-7)
        f_p = cylinder_interaction(law, pts + dx, center, R)[1]
        f_m = cylinder_interaction(law, pts - dx, center, R)[1]
        np.testing.assert_allclose(K[:, :, k], -(f_p - f_m) / (2 * h), rtol=1e-4, atol=1e-6)
    # at the centre itself the normal is defined ("below"), no NaN
    g0, n0 = gap_to_cylinder(center, center, R)
    assert g0 == -R and np.allclose(n0, [0.0, -1.0])


def test_lj_cut_energy_is_plain_lj_inside_and_zero_outside():
    r = np.array([1.5, 2.0 ** (1 / 6) * 1.5, 5.999, 6.0, 7.0])
    V = lj_cut_energy(r, EPS, SIGMA, RC)
    assert V[0] == 0.0 and V[1] == pytest.approx(-EPS) and V[2] < 0 and V[3] == V[4] == 0.0


# ---------------------------------------------------------------------------------------------- JKR

G, R_IND, GAMMA = 2.0, 200.0, 1.76


def test_pull_off_is_the_minimum_of_eq4():
    """Eqs. (5) and (6) are the extremum of Eq. (4)."""
    from scipy.optimize import minimize_scalar
    res = minimize_scalar(lambda a: jkr_force(a, G, R_IND, GAMMA), bounds=(0.1, 200.0),
                          method="bounded", options={"xatol": 1e-12})
    a_cr = jkr_pull_off_contact_radius(G, R_IND, GAMMA)
    assert res.x == pytest.approx(a_cr, rel=1e-7)
    assert res.fun == pytest.approx(-jkr_pull_off_force(G, R_IND, GAMMA), rel=1e-12)
    h = 1e-5 * a_cr
    dPda = (jkr_force(a_cr + h, G, R_IND, GAMMA) - jkr_force(a_cr - h, G, R_IND, GAMMA)) / (2 * h)
    assert abs(dPda) < 1e-8


def test_jkr_numbers_for_the_paper_case():
    assert jkr_pull_off_contact_radius(G, R_IND, GAMMA) == pytest.approx(17.77, abs=0.01)
    assert jkr_pull_off_force(G, R_IND, GAMMA) == pytest.approx(29.73, abs=0.01)


def test_fit_recovers_gamma_from_synthetic_eq4_data():
    a = np.linspace(5.0, 60.0, 40)
    P = jkr_force(a, G, R_IND, GAMMA)
    assert fit_jkr_gamma(a, P, G, R_IND) == pytest.approx(GAMMA, rel=1e-12)
    noisy = P + np.random.default_rng(1).normal(0.0, 0.05, a.size)
    assert fit_jkr_gamma(a, noisy, G, R_IND) == pytest.approx(GAMMA, rel=0.02)


def test_wrinkle_onset_matches_physics_md():
    assert wrinkle_onset_strain(2.0, 200.0) == pytest.approx(0.0241, abs=1e-4)
    assert wrinkle_wavelength(2.0, 2.0, 200.0) == pytest.approx(40.4, abs=0.05)
