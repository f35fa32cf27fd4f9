"""The energy is written once; its derivatives are consistent with it and with the references."""
import numpy as np
import pytest

from fem.material import NeoHookean, invariant_derivatives
from fem_vs_lattice.physics.references import first_piola_stress, neo_hookean_energy_density


def random_F(rng, shape=(7, 3)):
    F = np.eye(2) + 0.25 * rng.standard_normal(shape + (2, 2))
    J = np.linalg.det(F)
    F[J < 0, :, 0] *= -1  # keep det F > 0
    return F


def test_energy_and_stress_match_the_references():
    rng = np.random.default_rng(1)
    F = random_F(rng)
    d = invariant_derivatives(lambda I1, J: NeoHookean.strain_energy(I1, J, 2.0, 40.0), F)
    assert np.allclose(d.psi, neo_hookean_energy_density(F, 2.0, 40.0), rtol=1e-13, atol=1e-13)
    assert np.allclose(d.P.reshape(F.shape), first_piola_stress(F, 2.0, 40.0), rtol=1e-12, atol=1e-12)


def test_tangent_is_the_derivative_of_the_stress():
    rng = np.random.default_rng(2)
    F = random_F(rng)
    d = invariant_derivatives(lambda I1, J: NeoHookean.strain_energy(I1, J, 2.0, 40.0), F)
    h = 1e-6
    for c in range(4):
        dF = np.zeros(4)
        dF[c] = h
        Fp, Fm = (F.reshape(-1, 4) + dF).reshape(F.shape), (F.reshape(-1, 4) - dF).reshape(F.shape)
        fd = (first_piola_stress(Fp, 2.0, 40.0) - first_piola_stress(Fm, 2.0, 40.0)) / (2 * h)
        assert np.allclose(d.A[..., :, c], fd.reshape(d.P.shape), rtol=1e-6, atol=1e-6)


def test_mixed_energy_is_stationary_at_p_equal_lam_lnJ_and_gives_back_W():
    rng = np.random.default_rng(3)
    F = random_F(rng)
    J = np.linalg.det(F)
    lam = 40.0
    p = lam * np.log(J)
    d = invariant_derivatives(lambda I1, J, p: NeoHookean.mixed_energy(I1, J, p, 2.0, lam), F, p)
    assert np.allclose(d.dq[0], 0.0, atol=1e-13)
    assert np.allclose(d.psi, neo_hookean_energy_density(F, 2.0, lam), rtol=1e-12)
    assert np.allclose(d.P.reshape(F.shape), first_piola_stress(F, 2.0, lam), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("G, lam", [(0.0, 1.0), (-2.0, 40.0), (2.0, 0.0), (2.0, -1.0),
                                    (np.nan, 1.0), (2.0, np.inf), ("soft", 1.0)])
def test_non_positive_or_non_finite_moduli_are_refused(G, lam):
    with pytest.raises(ValueError, match="positive finite"):
        NeoHookean(G, lam)
