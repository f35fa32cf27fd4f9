"""Wrinkling of the lattice bilayer: the Hessian onset and the amplitude growth agree."""
import pytest

from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.physics.references import wrinkle_onset_strain


@pytest.fixture(scope="module")
def small_wrinkle():
    # two wrinkles of the paper's bilayer on a shallow cell
    return get_scene("wrinkle").run("lattice", {"L": 84, "lattice_H": 30, "strain_max": 0.036,
                                                "strain_step": 0.004})


def test_lattice_onset_from_hessian_matches_amplitude_growth(small_wrinkle):
    r = small_wrinkle["result"]
    assert r["n_waves"] == 2
    assert r["critical_strain_from_amplitude"] == pytest.approx(r["critical_strain"], rel=0.02)


def test_lattice_onset_is_near_the_classical_formula(small_wrinkle):
    # Eq. 3 is for an incompressible half space under a thin plate; the lattice film is 2 rows
    assert small_wrinkle["result"]["critical_strain"] == pytest.approx(
        wrinkle_onset_strain(2.0, 200.0), rel=0.08)


def test_no_period_doubling_right_after_onset(small_wrinkle):
    assert small_wrinkle["result"]["period_doubling_strain"] is None


# -- the Newton minimiser and the path predictor ---------------------------------------------------
import numpy as np  # noqa: E402

from lattice.wrinkle import BilayerCompression, PathPredictor  # noqa: E402


def _wrinkled_equilibrium(min_style):
    """One wrinkle of the paper's bilayer, 20 rows deep, 10 % past its onset, minimised from the
    flat state plus the critical mode at amplitude 0.3."""
    with BilayerCompression(2.0, 40.0, 200.0, 4000.0, 2, 42, 20, force_tolerance=1e-7,
                            min_style=min_style) as cell:
        e_c, mode = cell.critical_strain()
        e = 1.1 * e_c
        start = cell.flat_state(e) + 0.3 * mode / np.abs(mode[:, 1]).max()
        cell.compress_to(e, start)
        energy = cell.session.energy()
        y = cell.surface()[2]
        # the fundamental's amplitude: the wrinkle's phase along the periodic cell is neutral,
        # and half the peak-to-valley height of the 42 sampled atoms depends on it by up to
        # 1 - cos(pi / 42) = 0.28 %; the harmonic does not
        return energy, 2.0 * abs(np.fft.rfft(y)[1]) / len(y), cell.force_evaluations, cell.newton_stats


def test_newton_reaches_the_cg_equilibrium_with_far_fewer_force_evaluations():
    e_newton, a_newton, n_newton, stats = _wrinkled_equilibrium("newton")
    e_cg, a_cg, n_cg, _ = _wrinkled_equilibrium("cg")
    assert stats["fallbacks"] == 0
    assert e_newton == pytest.approx(e_cg, rel=1e-9)
    assert a_newton == pytest.approx(a_cg, rel=1e-6)
    assert a_newton > 0.3
    assert n_newton * 20 < n_cg


class _FlatCell:
    """Stand-in for BilayerCompression: flat state zero, a long box."""
    def flat_state(self, strain):
        return np.zeros((3, 2))

    def box_length(self, strain=None):
        return 1e6


@pytest.mark.parametrize("descend", [False, True], ids=["newton", "newton+descent"])
def test_newton_leaves_the_flat_saddle_past_onset_for_the_wrinkled_minimum(descend):
    """The flat bilayer 30 % past its onset is a saddle with no force along its unstable mode:
    Newton leaves it along the lowest mode (`lattice.newton_min._descend_along_lowest_mode`) and
    goes on by its shifted steps, or, with ``descend`` (a path's descent), by L-BFGS from the
    pushed state; both must end in the same stable wrinkled minimum.
    Measured: energy 31.9107436237 both, amplitude 1.059252; 42 factorisations (13 bends)
    against 10 (one bend, then 29 L-BFGS iterations)."""
    from fem_vs_lattice.physics.surface import surface_amplitude
    from lattice.newton_min import newton_minimize, preconditioned_descent

    with BilayerCompression(2.0, 40.0, 200.0, 4000.0, 2, 40, 40, force_tolerance=1e-7,
                            min_style="newton") as cell:
        e_c, _ = cell.critical_strain()
        strain = 1.3 * e_c
        cell.change_box(strain)
        cell.session.set_positions(cell.flat_state(strain))
        free, box = cell._free_dofs(), cell.box_length()
        runs = []

        def descent():
            runs.append(preconditioned_descent(cell.session, cell.lattice, free, box, 1e-7))

        stats = newton_minimize(cell.session, cell.lattice, free, box, 1e-7, max_iterations=100,
                                descend=descent if descend else None)
        assert stats.converged and stats.negative_curvature_steps >= 1      # it left the saddle
        assert bool(runs) == descend and all(r.converged for r in runs)
        assert cell.session.energy() == pytest.approx(31.9107436237, rel=1e-9)
        assert surface_amplitude(cell.surface()[2]) == pytest.approx(1.059252, rel=1e-5)
        assert cell.lowest_modes(cell.positions(), strain, k=1)[0][0] > -1e-9
        factorisations = stats.factorizations + sum(r.factorizations for r in runs)
        assert factorisations <= (10 if descend else 42)


def test_predictor_is_exact_for_square_root_growth():
    e_c = 0.02
    phi = np.arange(6.0).reshape(3, 2)
    predictor = PathPredictor(_FlatCell(), e_c)
    assert np.all(predictor.predict(0.01) == 0)
    for e in (0.021, 0.024):
        predictor.record(e, np.sqrt(e - e_c) * phi)
    assert predictor.wrinkled
    assert np.allclose(predictor.predict(0.03), np.sqrt(0.03 - e_c) * phi, rtol=1e-12)


def test_symmetric_seed_is_its_own_mirror_image():
    from lattice.builders import Material, bilayer
    from lattice.wrinkle import mirror_symmetric

    lat = bilayer(12, 3, 2, Material(2.0, 40.0), Material(200.0, 4000.0), periodic_x=True)
    X, Y = lat.positions.T
    mode = np.column_stack([np.sin(2 * np.pi * (X - 0.3) / 12), np.cos(2 * np.pi * (X - 0.3) / 12)]) * Y[:, None]
    sym, c = mirror_symmetric(lat.positions, mode, 12)
    assert c == 0.0  # the top atom with the largest |u_y| of cos(2 pi (x - 0.3) / 12)
    image = {(round(x) % 12, round(y)): i for i, (x, y) in enumerate(lat.positions)}
    for i, (x, y) in enumerate(lat.positions):
        j = image[((2 * round(c) - round(x)) % 12, round(y))]
        assert sym[j, 0] == pytest.approx(-sym[i, 0], abs=1e-14)
        assert sym[j, 1] == pytest.approx(sym[i, 1], abs=1e-14)
    assert np.abs(sym[:, 1]).max() > 0.5 * np.abs(mode[:, 1]).max()


# -- self-contact: the path stops where the top row crosses itself ---------------------------------
from lattice.wrinkle import SurfaceSelfContact, surface_crossing  # noqa: E402


def test_surface_crossing_finds_a_fold_and_its_periodic_image_and_passes_a_smooth_wave():
    x = np.arange(0.0, 40.0)
    assert surface_crossing(x, 3.0 * np.sin(2 * np.pi * x / 40.0), 40.0) is None
    # an overhang that does not close passes
    s = np.arange(0.0, 40.0) / 40.0
    assert surface_crossing(40 * s + 4.0 * np.sin(2 * np.pi * s), 5.0 * np.cos(2 * np.pi * s), 40.0) is None
    # a fold: the surface runs back under itself; segment 12 (10, 1) -> (9, -1) crosses
    # segment 9 (9, 0) -> (12, 1), nothing crosses before
    xf, yf = x.copy(), np.zeros(40)
    xf[10:14], yf[10:14] = [12.0, 11.0, 10.0, 9.0], [1.0, 2.0, 1.0, -1.0]
    assert surface_crossing(xf, yf, 40.0) == (9, 12)
    # across the seam: the last point reaches past the first one's periodic image
    xs, ys = x.copy(), np.zeros(40)
    xs[-1], ys[-1], ys[0], ys[1] = 41.5, 0.5, -0.5, 0.5
    assert surface_crossing(xs, ys, 40.0) is not None


def test_lattice_path_stops_with_the_crossing_atoms_when_the_surface_touches_itself():
    with BilayerCompression(2.0, 40.0, 200.0, 4000.0, 2, 40, 6) as cell:
        cell.compress_to(0.01)
        cell.check_surface(0.0)  # a flat compressed surface passes
        x_ref, x, y = cell.surface()
        box = cell.box_length()
        folded_x, folded_y = x.copy(), y.copy()
        folded_x[10:14] = x[9] + np.array([3.0, 2.0, 1.0, 0.0]) * box / 40  # the fold above
        folded_y[10:14] = y[10:14] + [1.0, 2.0, 1.0, -1.0]
        folded_x[:3] += box  # as LAMMPS wraps them into the periodic box
        cell.surface = lambda: (x_ref, folded_x, folded_y)
        with pytest.raises(SurfaceSelfContact) as info:
            cell.check_surface(0.005)
    stop = info.value
    assert (stop.last_good_strain, stop.strain) == (0.005, 0.01)
    assert stop.atoms == (int(cell.top[9]), int(cell.top[12]))
    assert f"atom id {cell.top[9] + 1}" in str(stop) and "between strain 0.0050 (last good) and 0.0100" in str(stop)


def test_surface_neck_is_the_width_of_a_closing_fold():
    from lattice.wrinkle import surface_neck
    x = np.arange(40.0)
    # a flat row: the nearest atoms more than 10 apart along it are 11 apart
    assert surface_neck(x, 0 * x, 40.0) == pytest.approx(11.0)
    # a slot 6 deep whose walls (atoms 10-16 and 24-30 along the row) stand 0.8 apart
    xs = np.concatenate([np.arange(10.0), np.full(7, 10.0), np.linspace(10.1, 10.7, 7), np.full(7, 10.8),
                         10.8 + np.arange(1.0, 10.0)])
    ys = np.concatenate([np.zeros(10), -np.arange(7.0), np.full(7, -6.0), -np.arange(6.0, -1.0, -1.0),
                         np.zeros(9)])
    assert surface_neck(xs, ys, xs[-1] + 1.0) == pytest.approx(0.8)


def _inverting_start(cell, strain):
    """The affine start at `strain` with one top atom pushed through its element."""
    start = cell.positions() * [1 - strain, 1 / (1 - strain)]
    start[cell.top[5], 1] -= 3.0
    return start


def test_lattice_path_that_finds_no_equilibrium_stops_with_its_strains_and_neck():
    from lattice.wrinkle import CompressionStopped
    with BilayerCompression(2.0, 40.0, 200.0, 4000.0, 2, 40, 6) as cell:
        with pytest.raises(CompressionStopped) as info:
            cell.compress_to(0.01, _inverting_start(cell, 0.01), substeps=0)
    stop = info.value
    assert (stop.last_good_strain, stop.strain) == (0.0, 0.01)
    assert stop.last_good_neck == pytest.approx(11.0)  # the flat reference row
    assert "no equilibrium found at strain 0.0100 (last good 0.0000" in str(stop) and "inverted" in str(stop)


def test_a_failed_increment_is_followed_in_halves_to_the_same_equilibrium():
    with BilayerCompression(2.0, 40.0, 200.0, 4000.0, 2, 40, 6) as cell:
        cell.compress_to(0.01)
        direct = cell.session.energy()
        cell.reset()
        cell.compress_to(0.01, _inverting_start(cell, 0.01))
        assert cell.substep_rescues == 1 and cell.strain == 0.01
        assert cell.session.energy() == pytest.approx(direct, rel=1e-8)


# -- the flat state's Newton on a column -----------------------------------------------------------
from lattice.hessian import energy_and_forces  # noqa: E402


def test_flat_state_of_a_40_row_cell_is_an_equilibrium_of_the_whole_cell():
    # the ladder's rung L = 42, H = 40 stopped here (max residual 9e-7 after 50 iterations) when
    # the energy test refused the exact Newton steps by round-off of the energy
    strain = 0.0002908145741024809
    with BilayerCompression(2.0, 40.0, 200.0, 4000.0, 2, 42, 40) as cell:
        x = cell.flat_state(strain)
        _, f = energy_and_forces(cell.lattice, x, cell.box_length(strain))
        free = cell._free_dofs()
    assert np.abs(f.ravel()[free]).max() < 1e-8
    # homogeneous in x: every row is straight, compressed by the strain
    rows = np.round(cell.lattice.positions[:, 1]).astype(int)
    assert np.ptp(x[rows == 40, 1]) < 1e-12
    assert x[1, 0] - x[0, 0] == pytest.approx(1.0 - strain, rel=1e-12)


def test_a_flat_row_is_not_read_as_crossing_itself_at_the_periodic_seam():
    """The closing segment and the first one's image share a point only to round-off: 59 of these
    200 flat rows were stopped as self-contact before (as the 84 x 20 cell at strain 0.025)."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        n, spacing = 84, 1.0 - rng.uniform(0.0, 0.3)
        x = np.arange(n) * spacing + rng.normal(0.0, 1e-13, n)
        x[0] = rng.choice([-1.0, 1.0]) * abs(rng.normal(0.0, 1e-15))
        assert surface_crossing(x, 20.46 + rng.normal(0.0, 1e-13, n), n * spacing) is None
