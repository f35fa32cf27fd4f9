"""FEM wrinkling of the bilayer (paper Sec. 3): onset by bifurcation analysis, post-buckling path."""
import numpy as np
import pytest

from fem import NeoHookean, NewtonSolver, State
from fem.wrinkle import (DEFAULT_STRAINS, FlatCellStability, PathStopped, SurfaceSelfContact,
                         bilayer_solid, cell_critical_strain, compress_bilayer, flat_displacement,
                         flat_lateral_stretch, neutral_stability_curve, surface_self_gap,
                         surface_self_intersects, _periodic_constraints)
from fem_vs_lattice.physics.references import (uniaxial_plane_strain, wrinkle_onset_strain,
                                       wrinkle_wavelength)
from fem_vs_lattice.physics.surface import (dominant_wave_count, onset_from_amplitude,
                                    period_doubling_ratio, surface_amplitude)

PAPER = dict(Gs=2.0, lam_s=40.0, Gf=200.0, lam_f=4000.0, h=2.0, H=300.0)


def bilayer(ratio, h=2.0, H=300.0, lam_over_G=20.0):
    Gs = 2.0
    return dict(Gs=Gs, lam_s=lam_over_G * Gs, Gf=ratio * Gs, lam_f=lam_over_G * ratio * Gs, h=h, H=H)


def onset(params, points=7, span=(0.8, 1.3), **mesh):
    lw = wrinkle_wavelength(params["h"], params["Gs"], params["Gf"])
    return neutral_stability_curve(**params, wavelengths=lw * np.linspace(*span, points), **mesh)


@pytest.fixture(scope="module")
def paper_onset():
    return onset(PAPER)


# ------------------------------------------------------------------------------------ flat state
def test_flat_lateral_stretch_is_the_plane_strain_uniaxial_state():
    for G, lam in ((2.0, 40.0), (200.0, 4000.0), (2.0, 2e4)):
        for stretch in (0.99, 0.9, 0.75):
            t = flat_lateral_stretch(NeoHookean(G, lam), stretch)
            assert t == pytest.approx(uniaxial_plane_strain(G, lam, stretch)["lateral_stretch"], rel=1e-13)


def test_analytic_flat_state_is_the_fem_newton_equilibrium_of_the_flat_cell():
    # the FEM's own Newton solve of the compressed flat bilayer cell (no imperfection) lands on
    # the analytic layer-wise homogeneous state (Eq. F)
    solid = bilayer_solid(**{k: PAPER[k] for k in ("Gs", "lam_s", "Gf", "lam_f", "h", "H")},
                          L=20.0, n_x=8)
    strain = 0.02
    solver = NewtonSolver(solid, _periodic_constraints(solid))
    u_fem = solver.solve(t_end=strain).state.u
    u_exact = flat_displacement(solid, strain, PAPER["h"])
    assert np.max(np.abs(u_fem - u_exact)) < 1e-9 * PAPER["H"]
    # and it is an equilibrium: the free residual vanishes there
    state = State(strain, u_exact, solid.pressure_for(u_exact))
    residual = solver.constraints.reduce_vector(solver.internal_force(state))
    assert np.abs(residual).max() < 1e-10 * PAPER["Gf"]


# ------------------------------------------------------------------------------------ onset
def test_onset_strain_and_wavelength_match_eq3_at_ratio_100(paper_onset):
    eps_w = wrinkle_onset_strain(PAPER["Gs"], PAPER["Gf"])           # 0.0241
    lam_w = wrinkle_wavelength(PAPER["h"], PAPER["Gs"], PAPER["Gf"])  # 40.4
    assert paper_onset["critical_strain"] == pytest.approx(eps_w, rel=0.03)
    assert paper_onset["wavelength"] == pytest.approx(lam_w, rel=0.03)
    # measured: 0.02396 (-0.7 %), deformed period 41.05 (+1.5 %), reference 42.06 (+4.0 %)
    assert paper_onset["critical_strain"] == pytest.approx(0.02396, rel=2e-3)
    assert paper_onset["wavelength"] == pytest.approx(
        paper_onset["wavelength_reference"] * (1 - paper_onset["critical_strain"]))


def test_neutral_stability_curve_is_u_shaped_with_the_minimum_inside(paper_onset):
    eps = np.array(paper_onset["curve"]["critical_strain"])
    Lc = np.array(paper_onset["curve"]["wavelength_reference"])
    i = int(np.argmin(eps))
    assert 0 < i < len(eps) - 1
    assert np.all(np.diff(eps[:i + 1]) < 0) and np.all(np.diff(eps[i:]) > 0)
    # the refined minimum lies between the grid neighbours and below every grid point
    assert Lc[i - 1] < paper_onset["wavelength_reference"] < Lc[i + 1]
    assert paper_onset["critical_strain"] <= eps.min() + 1e-9


def test_critical_mode_is_one_sinusoidal_wave_decaying_into_the_substrate(paper_onset):
    mode = paper_onset["mode"]
    x, uy = np.array(mode["x_reference"]), np.array(mode["uy"])
    Lc = paper_onset["wavelength_reference"]
    assert np.abs(uy).max() == pytest.approx(1.0)
    assert dominant_wave_count(x, uy, Lc) == 1
    c = np.abs(np.fft.rfft(np.interp(np.arange(256) * Lc / 256, x, uy, period=Lc)))
    assert c[1] > 30 * np.max(c[2:])                              # one clean wave (odd harmonics tiny)
    # below the film u_y decays like a half-space solution (A + B k z) exp(-k z), z the depth
    # under the interface: between the shear-free-like exp(-k z) and the no-slip (1 + k z) exp(-k z)
    P, D = mode["node_positions"], mode["displacement"]
    H, h, k = PAPER["H"], PAPER["h"], 2 * np.pi / Lc
    z = np.array(sorted({round(H - h - y, 9) for y in P[:, 1] if 3.0 < H - h - y < 1.5 * Lc}))
    amp = np.array([np.abs(D[np.abs(P[:, 1] - (H - h - zi)) < 1e-6, 1]).max() for zi in z])
    assert np.all(np.diff(amp) < 0)
    assert np.all(amp > np.exp(-k * z)) and np.all(amp < (1 + k * z) * np.exp(-k * z))
    assert amp[z >= Lc].max() < 0.03


def test_flat_state_is_stable_below_onset_and_unstable_above(paper_onset):
    Lc, eps_c = paper_onset["wavelength_reference"], paper_onset["critical_strain"]
    cell = FlatCellStability(**PAPER, Lc=Lc)
    assert cell.unstable_directions(0.98 * eps_c) == 0
    assert cell.lowest_eigenvalue(0.98 * eps_c)[0] > 0
    assert cell.unstable_directions(1.02 * eps_c) > 0
    # independently, on the full periodic cell of one wavelength with the solver's own periodic
    # ties (all wave counts, the x translation held by one node): the same verdict by inertia
    solid = bilayer_solid(**{k: PAPER[k] for k in ("Gs", "lam_s", "Gf", "lam_f", "h", "H")}, L=Lc, n_x=32)
    solver = NewtonSolver(solid, _periodic_constraints(solid))

    def flat(strain):
        u = flat_displacement(solid, strain, PAPER["h"])
        return State(strain, u, solid.pressure_for(u))

    assert solver.unstable_directions(flat(0.98 * eps_c)) == 0
    assert solver.unstable_directions(flat(1.02 * eps_c)) >= 1


def test_onset_does_not_depend_on_the_depth_beyond_a_wavelength(paper_onset):
    # the wrinkle decays like exp(-2 pi y / lambda): H = 60 (1.4 wavelengths) or 100 changes the
    # critical strain at the onset wavelength by far less than the 6 % lattice tolerance; what
    # differences there are (3e-4) come from the mesh, whose grading is rescaled to fit H
    Lc = paper_onset["wavelength_reference"]
    eps = {H: cell_critical_strain(**{**PAPER, "H": H}, Lc=Lc) for H in (300.0, 100.0, 60.0)}
    assert eps[300.0] == pytest.approx(paper_onset["critical_strain"], rel=1e-6)
    assert eps[100.0] == pytest.approx(eps[300.0], rel=1e-3)
    assert eps[60.0] == pytest.approx(eps[300.0], rel=1e-3)


def test_onset_tracks_eq3_at_ratio_1000():
    # measured: 0.005208 vs 0.005200 (+0.16 %), deformed period 87.30 vs 87.13 (+0.19 %); the
    # mesh has 66 x intervals per wavelength here (automatic: top elements <= 1.4 film rows long)
    params = bilayer(1000)
    r = onset(params, points=6)
    assert r["cells_per_wavelength"] >= 64
    assert r["critical_strain"] == pytest.approx(wrinkle_onset_strain(params["Gs"], params["Gf"]), rel=0.005)
    assert r["wavelength"] == pytest.approx(wrinkle_wavelength(params["h"], params["Gs"], params["Gf"]), rel=0.005)


@pytest.mark.slow
def test_onset_is_mesh_converged():
    # default mesh (32 x intervals per wavelength, 2 elements through the film, growth 1.25)
    # against twice and four times finer everywhere: < 0.1 % in strain, < 0.3 % in wavelength
    base = onset(PAPER, points=5, span=(0.95, 1.15))
    fine = onset(PAPER, points=5, span=(0.95, 1.15), cells_per_wavelength=64, film_layers=4, growth=1.12)
    finer = onset(PAPER, points=5, span=(0.95, 1.15), cells_per_wavelength=128, film_layers=8, growth=1.06)
    for r in (base, fine):
        assert r["critical_strain"] == pytest.approx(finer["critical_strain"], rel=1e-3)
        assert r["wavelength_reference"] == pytest.approx(finer["wavelength_reference"], rel=3e-3)


@pytest.mark.slow
def test_full_neutral_stability_curve_is_depth_independent():
    lw = wrinkle_wavelength(PAPER["h"], PAPER["Gs"], PAPER["Gf"])
    curves = {H: neutral_stability_curve(**{**PAPER, "H": H}, wavelengths=lw * np.linspace(0.6, 1.6, 11))
              for H in (300.0, 100.0, 60.0)}
    for H in (100.0, 60.0):
        assert curves[H]["critical_strain"] == pytest.approx(curves[300.0]["critical_strain"], rel=1e-3)
        assert curves[H]["wavelength_reference"] == pytest.approx(curves[300.0]["wavelength_reference"], rel=5e-3)


# ------------------------------------------------------------------------------------ input
@pytest.mark.parametrize("change", [dict(h=300.0), dict(h=400.0), dict(Gs=0.0), dict(Gf=-1.0),
                                    dict(lam_s=0.0), dict(lam_f=float("nan")), dict(H=-5.0)])
def test_bad_bilayer_input_is_refused(change):
    params = {**PAPER, **change}
    with pytest.raises(ValueError):
        neutral_stability_curve(**params, wavelengths=[30.0, 40.0, 50.0])
    with pytest.raises(ValueError):
        compress_bilayer(**params, L=84.0, n_waves=2, strains=[0.0, 0.01])


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="at least 3"):
        neutral_stability_curve(**PAPER, wavelengths=[40.0, 50.0])
    with pytest.raises(ValueError, match="unknown mesh option"):
        neutral_stability_curve(**PAPER, wavelengths=[30.0, 40.0, 50.0], surface_size=1.0)
    with pytest.raises(ValueError, match="cells_per_wavelength"):
        neutral_stability_curve(**PAPER, wavelengths=[30.0, 40.0, 50.0], cells_per_wavelength=15)
    with pytest.raises(ValueError, match="no interior minimum"):
        neutral_stability_curve(**PAPER, wavelengths=[20.0, 25.0, 30.0])
    with pytest.raises(ValueError, match="strains"):
        compress_bilayer(**PAPER, L=84.0, n_waves=2, strains=[0.02, 0.01])


# ------------------------------------------------------------------------------------ self-contact
def test_surface_self_intersection_is_detected_and_a_smooth_wave_passes():
    x = np.linspace(0.0, 10.0, 200, endpoint=False)
    assert not surface_self_intersects(x, np.sin(2 * np.pi * x / 10.0), 10.0)
    # a fold: the surface bends over itself (x goes back), crossing an earlier part
    s = np.linspace(0, 1, 400, endpoint=False)
    xf = 10 * s + 3.0 * np.sin(2 * np.pi * s)            # non-monotonic in x
    yf = 2.0 * np.sin(4 * np.pi * s)
    assert surface_self_intersects(xf, yf, 10.0)
    # an overhang that does not cross is allowed
    xo = 10 * s + 1.2 * np.sin(2 * np.pi * s)
    yo = 1.5 * np.cos(2 * np.pi * s)
    assert not surface_self_intersects(xo, yo, 10.0)
    # crossing its periodic image across x = 0 / L
    xi = 10 * s
    xi[-5:] += 1.0                                       # last points pushed past the period end
    yi = np.zeros_like(s)
    yi[-5:] = np.linspace(-0.5, 0.5, 5)
    yi[:3] = [0.3, -0.3, 0.0]
    assert surface_self_intersects(xi, yi, 10.0)


def test_a_flat_surface_is_no_self_contact_at_the_periodic_seam():
    """The closing segment and the first segment's periodic image share the point x[0] + period
    only to round-off. With x[0] a few 1e-6 off zero (the compressed cell's first top node) and
    a nearly flat surface, that noise used to read as a crossing: the L = 378, H = 20 cell (h = 2,
    9 waves) was stopped at strain 0.007, before onset. Measured with the old test: 19 false
    alarms in these 200 flat surfaces."""
    rng = np.random.default_rng(1)
    period, n = 374.22, 100
    for _ in range(200):
        x = rng.uniform(1e-7, 1e-5) + np.arange(n) * period / n
        y = 20.185 + 1e-3 * np.sin(2 * np.pi * 9 * x / period + rng.uniform(0, 2 * np.pi)) \
            + 1e-5 * rng.standard_normal(n)
        assert not surface_self_intersects(x, y, period)


def test_surface_gap_is_the_neck_of_a_closing_fold():
    # flat surface: the nearest points more than `separation` apart (along it) are that far apart
    x = np.linspace(0.0, 10.0, 101)[:-1]
    assert surface_self_gap(x, 0 * x, x, 10.0, 10.0, 2.05) == pytest.approx(2.1, abs=1e-9)
    # a slot 5 deep and 1 wide: the gap is the slot width
    pts = np.array([(0, 0), (4.5, 0), (4.5, -5), (5.5, -5), (5.5, 0), (10, 0)], float)
    seg = [np.linspace(a, b, 41)[:-1] for a, b in zip(pts[:-1], pts[1:])]
    xy = np.vstack(seg)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    assert surface_self_gap(xy[:, 0], xy[:, 1], s, s[-1] + 0.1125, 10.0, 2.0) == pytest.approx(1.0, abs=1e-9)


# ------------------------------------------------------------------------------------ post-buckling
def test_compression_wrinkles_the_surface_with_the_seeded_wave_count_past_onset():
    # two wrinkles on a cell of two onset wavelengths, coarse mesh: flat (only the imperfection)
    # below onset, wrinkled with two waves above, no NaN, every state admissible
    L = 2 * 42.06
    r = compress_bilayer(**PAPER, L=L, n_waves=2, strains=[0.0, 0.01, 0.02, 0.022, 0.024, 0.025, 0.026, 0.028, 0.03, 0.035],
                         seed_amplitude=1e-3, cells_per_wavelength=16)
    A = [surface_amplitude(y) for y in r["surface_y"]]
    assert A[0] == pytest.approx(1e-3, rel=0.1)
    assert A[2] < 0.01                                    # below onset: the imperfection, amplified
    assert A[-1] > 1.0                                    # above onset: a wrinkle of order h/2
    assert np.all(np.diff(A) > 0)
    assert all(dominant_wave_count(r["x_reference"], y, L) == 2 for y in r["surface_y"])
    assert all(np.all(np.isfinite(y)) for y in r["surface_y"])
    assert min(r["min_J"]) > 0 and all(n == 0 for n in r["unstable_directions"][1:])
    assert r["critical_strain_n_waves"] == pytest.approx(0.02396, rel=5e-3)
    assert len(r["x_reference"]) == len(r["surface_y"][0]) and r["dofs"] > 0


def test_a_seed_off_the_critical_wave_count_is_found_beyond_the_six_lowest_modes():
    # eight onset wavelengths with six waves seeded: at the 6-wave crossing the 7- to 10-wave
    # pairs are further past theirs and come first (the case of the paper's Sec. 5.1 cell, where
    # 48 and 49 waves come before the 50 seeded); the seed is still the 6-wave mode
    L = 337.0
    r = compress_bilayer(**PAPER, L=L, n_waves=6, strains=[0.005], cells_per_wavelength=16)
    assert r["seed_mode_wave_content"] >= 0.9
    assert dominant_wave_count(r["x_reference"], r["surface_y"][0], L) == 6


@pytest.mark.slow
def test_paper_path_wrinkles_doubles_its_period_then_stops_as_its_folds_close(tmp_path):
    # the paper's cell (L = 337, 8 wrinkles) compressed towards 30 %: onset, period doubling near
    # 0.2 and, past 25 %, the doubled valleys fold. The path stops past 0.25 with the last good
    # strain, never recording an overlapping surface or a NaN: where the surface touches itself
    # (bracketed), or where Newton can no longer follow the closing fold (measured: it creeps
    # from 0.26 on, gap 2.9, until the compression's iteration budget ends it)
    strains = np.unique(np.concatenate([DEFAULT_STRAINS, np.round(np.arange(0.25, 0.30 + 1e-9, 0.005), 6)]))
    with pytest.raises(PathStopped) as info:
        compress_bilayer(**PAPER, L=337.0, strains=strains, vtu_dir=tmp_path, vtu_strains=(0.1, 0.25))
    stop = info.value
    r = stop.result
    assert 0.25 < stop.last_good_strain < 0.30
    if isinstance(stop, SurfaceSelfContact):
        assert stop.last_good_strain < stop.contact_strain < 0.30
    else:
        assert "iteration_budget" in str(stop) or "consecutive cuts" in str(stop)
        assert r["surface_gap"][-1] < 2 * PAPER["h"]      # the folds closed to under two film thicknesses
    assert not surface_self_intersects(*stop.last_good_surface, 337.0 * (1 - stop.last_good_strain))
    assert r["strain"][-1] <= stop.last_good_strain and 0.25 in r["strain"]
    assert all(np.all(np.isfinite(y)) for y in r["surface_y"]) and min(r["min_J"]) > 0
    assert not any(surface_self_intersects(x, y, 337.0 * (1 - e))
                   for e, x, y in zip(r["strain"], r["surface_x"], r["surface_y"]))
    A = [surface_amplitude(y) for y in r["surface_y"]]
    e_c, _ = onset_from_amplitude(r["strain"], A, r["seed_amplitude"])
    assert e_c == pytest.approx(r["critical_strain_n_waves"], rel=0.06)
    ratio = [period_doubling_ratio(r["x_reference"], y, r["L"], 8) for y in r["surface_y"]]
    doubled = [e for e, q in zip(r["strain"], ratio) if q >= 0.1]
    assert doubled and 0.15 <= doubled[0] <= 0.22
    assert all(dominant_wave_count(r["x_reference"], y, r["L"]) == 8
               for e, y in zip(r["strain"], r["surface_y"]) if 0.03 <= e <= 0.18)
    assert len(r["vtu_files"]) == 2


def test_period_doubling_ratio_reads_the_half_frequency_of_even_and_odd_cells():
    # even n: the content at n/2; odd n (no doubled period fits the cell): the larger of the two
    # wave counts next to n/2, on non-uniform reference nodes as the meshes have them
    L = 300.0
    x = np.sort(np.random.default_rng(3).uniform(0, L, 1500))
    k = 2 * np.pi / L
    even = np.cos(8 * k * x) + 0.3 * np.cos(4 * k * x + 0.7)
    odd = np.cos(25 * k * x) + 0.2 * np.cos(12 * k * x) + 0.45 * np.cos(13 * k * x + 1.0)
    assert period_doubling_ratio(x, even, L, 8) == pytest.approx(0.3, abs=0.01)
    assert period_doubling_ratio(x, odd, L, 25) == pytest.approx(0.45, abs=0.02)
    assert period_doubling_ratio(x, np.cos(25 * k * x), L, 25) < 0.01
