"""Scene `jkr` helpers: the indenter registry of the lattice against the fixed-registry adhesion law,
the approach/retraction gamma fits, and the moduli behind the Tabor parameter."""
import numpy as np
import pytest

from fem_vs_lattice.physics.adhesion import _fixed_registry_profile
from fem_vs_lattice.physics.references import (jkr_force, neo_hookean_energy_density, plane_strain_modulus,
                                       tabor_parameter)
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.scenes.jkr import branch_gamma_fits
from fem_vs_lattice.scenes.base import SceneError
from lattice.indent import IndentationSession

G, LAM, EPS, SIGMA, RC = 2.0, 40.0, 0.5, 1.5, 6.0


@pytest.mark.parametrize("shift", [0.0, 0.5])
def test_the_unrelaxed_lattice_pulls_each_indenter_particle_by_the_fixed_registry_law(shift):
    """On the undeformed block every indenter particle at (x, H + g) feels exactly the traction of
    the flat-line law (A2) at gap g and registry x mod 1: the shift puts the axis at L/2 + s."""
    L, H, gap = 140, 14, 2.0
    with IndentationSession(G, LAM, 200.0, EPS, SIGMA, RC, L, H, initial_gap=gap, max_depth=1.0,
                            registry_shift=shift) as s:
        x = s.positions()
        s.set_positions(x)          # one force evaluation, nothing relaxed
        ind = x[s.model.indenter]
        lowest = ind[np.argmin(ind[:, 1])]
        assert lowest[0] == pytest.approx(L / 2 + shift, abs=1e-12)
        # traction = -dphi/dg of (A2), particle by particle (each has its own registry)
        expected = -sum(float(_fixed_registry_profile(yi - H, EPS, SIGMA, RC, xi % 1.0)[1])
                        for xi, yi in ind)
        assert expected < -1.0      # attraction
        assert s.force()[1] == pytest.approx(expected, rel=1e-9)


def test_registry_shift_outside_one_spacing_is_refused():
    with pytest.raises(ValueError, match="0 <= s < 1"):
        IndentationSession(G, LAM, 20.0, EPS, SIGMA, RC, 60, 30, registry_shift=1.0)


def _curve(a_approach, a_retraction, gamma_approach, gamma_retraction, R=100.0):
    a = np.concatenate([[0.0], a_approach, a_retraction, [0.0]])
    P = np.concatenate([[0.0], jkr_force(a_approach, G, R, gamma_approach),
                        jkr_force(a_retraction, G, R, gamma_retraction), [0.0]])
    phase = ["approach"] * (1 + len(a_approach)) + ["retraction"] * (len(a_retraction) + 1)
    depth = np.concatenate([[0.0], np.arange(1, len(a) - 1), [len(a)]])  # any points, distinct depths
    return {"curve": {"depth": list(depth), "contact_radius": list(a), "force": list(P), "phase": phase}}


def test_branch_fits_recover_each_branchs_gamma():
    a = np.linspace(5.0, 30.0, 12)
    fits = branch_gamma_fits(_curve(a, a[::-1], 1.5, 1.8), G, 100.0)
    assert fits["approach"] == pytest.approx(1.5, rel=1e-12)
    assert fits["retraction"] == pytest.approx(1.8, rel=1e-12)
    fits = branch_gamma_fits(_curve(a[:2], a, 1.5, 1.8), G, 100.0)
    assert fits["approach"] is None      # fewer than 3 contact points


def test_plane_strain_modulus_is_the_small_strain_stiffness_of_the_energy():
    """Plane strain, stretched in x with the y stress free: W = E* e^2 / 2 to second order, with
    the lateral strain -nu/(1 - nu) e, nu = lam / (2 (lam + G))."""
    h = 1e-4
    nu = LAM / (2 * (LAM + G))
    t = -nu / (1 - nu) * h
    F = np.diag([1 + h, 1 + t])
    energy = neo_hookean_energy_density(F, G, LAM)
    assert 2 * energy / h**2 == pytest.approx(plane_strain_modulus(G, LAM), rel=1e-3)
    assert plane_strain_modulus(G, 1e12) == pytest.approx(4 * G, rel=1e-9)


def test_tabor_parameter_grows_as_the_cube_root_of_R():
    E = plane_strain_modulus(G, LAM)
    mu = [tabor_parameter(R, 1.68, E, 1.58) for R in (100.0, 800.0)]
    assert mu[1] / mu[0] == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(ValueError, match="> 0"):
        tabor_parameter(0.0, 1.68, E, 1.58)


def _two_branch_curve(shift_retraction, teeth=0):
    """A smooth P(d) = (d - 3)^2 - 10 on both branches, a = d + 5; the retraction shifted by
    ``shift_retraction`` (more tension) and, with ``teeth``, saw-toothed by snaps of height 1."""
    d_in, d_out = np.linspace(0.0, 4.0, 41), np.linspace(4.0, 0.0, 401)
    P_in, P_out = (d_in - 3) ** 2 - 10, (d_out - 3) ** 2 - 10 + shift_retraction
    jumps = []
    if teeth:
        phase_in_tooth = np.mod(np.arange(len(d_out)), 20)
        P_out = P_out - 0.5 + phase_in_tooth * (-1.0 / 19)      # falls by 1 over a tooth ...
        jumps = [dict(phase="retraction", kind="trapping", index=41 + k, force_before=P_out[k - 1],
                      force_after=P_out[k]) for k in range(20, len(d_out), 20)]   # ... and snaps back
    curve = {"depth": list(d_in) + list(d_out), "force": list(P_in) + list(P_out),
             "contact_radius": list(d_in + 5) + list(d_out + 5),
             "phase": ["approach"] * len(d_in) + ["retraction"] * len(d_out)}
    return {"curve": curve, "jumps": jumps}


def test_branch_offsets_measure_the_shift_of_each_branch():
    from fem_vs_lattice.report.jkr import branch_offsets

    off = branch_offsets(_two_branch_curve(-1.5), _two_branch_curve(0.0))
    assert off["approach"][0] == pytest.approx(0.0, abs=1e-12)
    assert off["retraction"][0] == pytest.approx(-1.5, abs=1e-12)
    assert off["retraction"][1] == pytest.approx(0.0, abs=1e-12)


def test_sawtooth_reports_the_tooth_height_at_the_snaps():
    from fem_vs_lattice.report.jkr import sawtooth

    t = sawtooth(_two_branch_curve(0.0, teeth=True))
    # the snap's rise is the tooth (1) plus the smooth curve's change over one step (< 0.06)
    assert t["force_rise"] == pytest.approx(1.0, abs=0.06)
    assert t["snaps"] == 20


def test_the_lattice_minimiser_is_a_choice_newton_by_default():
    assert get_scene("jkr").resolve("lattice")["min_style"] == "newton"
    with pytest.raises(SceneError, match=r"min_style must be one of \['newton', 'cg'\]"):
        get_scene("jkr").run("lattice", {"min_style": "fire"})


def test_the_depth_weighted_gamma_fit_does_not_follow_where_the_path_put_its_points():
    # a sawtooth about Eq. 4 (teeth of 0.2 in depth, zero mean each), sampled once evenly and once
    # with five times the points in the last tenth of each tooth, where the driver's aimed steps
    # and probes put them: the plain fit moves with the sampling, the depth-weighted one does not
    from fem_vs_lattice.physics.references import fit_jkr_gamma
    from fem_vs_lattice.scenes.jkr import depth_weighted_gamma_fit

    G, R, gamma = 2.0, 200.0, 1.7
    even = np.linspace(0.0, 4.0, 2001)
    ends = even[(even / 0.2) % 1.0 > 0.9]
    dense = np.sort(np.concatenate([even] + [ends + k * 0.2e-3 / 5 for k in range(1, 5)]))

    def result(d):
        a = 5.0 + 5.0 * d
        P = jkr_force(a, G, R, gamma) + 2.0 * ((d / 0.2) % 1.0 - 0.5)
        curve = dict(depth=list(d), contact_radius=list(a), force=list(P), phase=["approach"] * len(d))
        return {"curve": curve}, a, P

    (r_even, a_even, P_even), (r_dense, a_dense, P_dense) = result(even), result(dense)
    plain = fit_jkr_gamma(a_even, P_even, G, R), fit_jkr_gamma(a_dense, P_dense, G, R)
    weighted = depth_weighted_gamma_fit(r_even, G, R), depth_weighted_gamma_fit(r_dense, G, R)
    assert weighted[0] == pytest.approx(gamma, rel=2e-3) and plain[0] == pytest.approx(gamma, rel=2e-3)
    assert abs(plain[1] / plain[0] - 1) > 0.01                   # the plain fit follows the points
    assert abs(weighted[1] / weighted[0] - 1) < 0.1 * abs(plain[1] / plain[0] - 1)
