"""The graded lattice (spacing 1 on top, coarser elements of the same energy below, hanging nodes
tied to their masters) is the same discretisation as the uniform one: exact for affine deformation
once the ties are eliminated (x = T q, forces T^T f, Hessian T^T K T)."""
import numpy as np
import pytest

from fem_vs_lattice.physics.references import neo_hookean_energy_density
from lattice.builders import Grading, Material, graded_bands, graded_bilayer, graded_block
from lattice.datafile import coefficient_commands
from lattice.engine import LatticeError, LatticeSession
from lattice.hessian import energy_and_forces, stiffness_matrix
from lattice.ties import hanging_dofs, tie_matrix, tie_positions

SUBSTRATE, FILM = Material(2.0, 40.0), Material(200.0, 4000.0)
GRADING = Grading(fine_rows=4, coarsest_spacing=4, transition_rows=2)


def _interior_unknowns(lat):
    """Dofs of the nodes off the block's outer boundary, hanging nodes left out."""
    X, Y = lat.positions.T
    (xlo, xhi), (ylo, yhi) = lat.box
    inside = (X > xlo) & (X < xhi) & (Y > ylo) & (Y < yhi)
    return np.setdiff1d(np.flatnonzero(np.repeat(inside, 2)), hanging_dofs(lat))


def test_bands_fill_the_height_with_doubling_spacings():
    assert graded_bands(20, GRADING) == [(4, 3), (2, 2), (1, 4)]
    assert graded_bands(300, Grading(20, 16, 4)) == [(16, 14), (8, 4), (4, 4), (2, 4), (1, 20)]
    # 279 - 20 - 4 x (2 + 4 + 8) = 203 = 12 x 16 + 11, and 11 = 1 + 2 + 8: one more row of
    # spacing 1, 2 and 8
    assert graded_bands(279, Grading(20, 16, 4)) == [(16, 12), (8, 5), (4, 4), (2, 5), (1, 21)]
    for H, g in ((300, Grading(10, 16, 4)), (97, Grading(7, 8, 3))):
        assert sum(s * r for s, r in graded_bands(H, g)) == H
    with pytest.raises(ValueError, match="too small"):
        graded_bands(10, GRADING)
    with pytest.raises(ValueError, match="power of two"):
        Grading(4, 6)


def test_graded_block_layout_and_ties():
    lat = graded_block(8, 20, SUBSTRATE, GRADING)
    # rows y = 0, 4, 8 of 3 nodes, y = 12 (interface) and 14 of 5, y = 16 (interface) to 20 of 9
    assert lat.n_atoms == 9 + 5 + 5 + 5 * 9
    assert len(lat.elements) == 2 * 3 + 4 * 2 + 8 * 4
    assert np.array_equal(lat.type_area, [1.0, 4.0, 16.0])
    t = lat.ties
    # hanging nodes: x = 2, 6 on y = 12; x = 1, 3, 5, 7 on y = 16, each midway between its masters
    assert sorted(map(tuple, lat.positions[t.hanging])) == [
        (1, 16), (2, 12), (3, 16), (5, 16), (6, 12), (7, 16)]
    assert np.allclose(lat.positions[t.hanging], 0.5 * lat.positions[t.masters].sum(axis=1))
    assert np.allclose(t.weights, 0.5)
    # a hanging node is a corner of the fine elements above it only; a master of coarse ones too
    area = lat.type_area[lat.element_type - 1]
    for node in t.hanging:
        fine = 4.0 if lat.positions[node, 1] == 12 else 1.0
        assert set(area[np.any(lat.elements == node, axis=1)]) == {fine}
    assert set(area[np.any(lat.elements == t.masters[0, 0], axis=1)]) == {4.0, 16.0}
    # columns x = 0 and 8: y = 0, 4, 8, 12, 14, 16, 17, 18, 19, 20
    assert {k: len(v) for k, v in lat.groups.items()} == {"bottom": 3, "top": 9, "left": 10,
                                                          "right": 10}
    # same spring rule as the uniform lattice: interior fine edge G/6, outer edge G/12
    assert np.allclose(lat.bond_K, [2 / 12, 2 / 6])
    assert coefficient_commands(lat)[-3:] == ["improper_coeff 1 2 40 1", "improper_coeff 2 2 40 4",
                                              "improper_coeff 3 2 40 16"]


def test_graded_bilayer_types_and_periodic_ties():
    lat = graded_bilayer(12, 20, 2, SUBSTRATE, FILM, GRADING)
    # spacing-1 substrate and film first, as the uniform bilayer's types 1 and 2
    assert lat.materials == (SUBSTRATE, FILM, SUBSTRATE, SUBSTRATE)
    assert np.array_equal(lat.type_area, [1.0, 1.0, 4.0, 16.0])
    film = lat.element_type == 2
    assert np.count_nonzero(film) == 2 * 12
    # the last hanging node of the fine interface wraps onto x = 0
    X, Y = lat.positions[lat.ties.hanging].T
    last = int(np.argmax(X + 100 * Y))
    assert tuple(lat.positions[lat.ties.hanging[last]]) == (11.0, 16.0)
    assert [tuple(p) for p in lat.positions[lat.ties.masters[last]]] == [(10.0, 16.0), (0.0, 16.0)]
    assert np.allclose(lat.bond_K, [2 / 12, 2 / 6, 200 / 12, 202 / 12, 200 / 6])
    with pytest.raises(ValueError, match="multiple of the coarsest spacing"):
        graded_bilayer(14, 20, 2, SUBSTRATE, FILM, GRADING)
    with pytest.raises(ValueError, match="must reach the fine band"):
        graded_bilayer(12, 20, 6, SUBSTRATE, FILM, GRADING)


AFFINE = {"stretch": [[1.2, 0.0], [0.0, 0.9]],
          "shear": [[1.0, 0.4], [0.0, 1.0]],
          "compression": [[0.8, 0.0], [0.0, 1.15]],
          "general": [[1.1, 0.3], [-0.1, 0.9]]}


@pytest.mark.parametrize("name", sorted(AFFINE))
def test_graded_block_is_exact_for_affine_deformation(name):
    F = np.array(AFFINE[name])
    lat = graded_block(8, 20, SUBSTRATE, GRADING)
    x = lat.positions @ F.T    # hanging nodes included: they lie on the interpolation
    assert np.allclose(tie_positions(lat, x), x, rtol=0, atol=1e-14)
    expected = neo_hookean_energy_density(F, 2.0, 40.0) * 8 * 20
    T = tie_matrix(lat, _interior_unknowns(lat))
    energy, f = energy_and_forces(lat, x)
    with LatticeSession(lat) as s:
        s.set_positions(x)
        assert s.energy() == pytest.approx(expected, rel=1e-10)
        f_lammps = s.forces()
    assert energy == pytest.approx(expected, rel=1e-10)
    scale = np.abs(f).max()
    # without the ties a hanging node is out of balance (elements on one side only) ...
    assert np.abs(f[lat.ties.hanging]).max() > 0.1 * scale
    # ... with them (T^T f) every free node is
    for forces in (f, f_lammps):
        assert np.abs(T.T @ forces.ravel()).max() < 1e-12 * scale


@pytest.mark.parametrize("F", [[[0.97, 0.0], [0.0, 1.04]], [[1.05, 0.3], [0.0, 0.95]]])
def test_periodic_graded_bilayer_is_exact_for_affine_deformation(F):
    F = np.array(F)
    lat = graded_bilayer(12, 20, 2, SUBSTRATE, FILM, GRADING)
    length = 12 * F[0, 0]
    x = lat.positions @ F.T
    expected = (neo_hookean_energy_density(F, 2.0, 40.0) * 12 * 18
                + neo_hookean_energy_density(F, 200.0, 4000.0) * 12 * 2)
    with LatticeSession(lat) as s:
        s.commands(f"change_box all x final 0.0 {length:.17g} units box")
        s.set_positions(x)
        assert s.energy() == pytest.approx(expected, rel=1e-10)
    assert energy_and_forces(lat, x, length)[0] == pytest.approx(expected, rel=1e-10)


def test_reduced_hessian_is_the_derivative_of_lammps_reduced_forces():
    lat = graded_block(8, 20, SUBSTRATE, GRADING)
    rng = np.random.default_rng(4)
    x = tie_positions(lat, lat.positions + 0.08 * rng.standard_normal(lat.positions.shape))
    free = np.setdiff1d(np.arange(2 * lat.n_atoms), hanging_dofs(lat))
    T = tie_matrix(lat, free)
    K = (T.T @ stiffness_matrix(lat, x) @ T).toarray()
    h = 1e-6
    K_fd = np.empty_like(K)
    with LatticeSession(lat) as s:
        for k in range(len(free)):
            step = h * T[:, k].toarray().reshape(x.shape)
            s.set_positions(x + step)
            plus = T.T @ s.last_forces().ravel()
            s.set_positions(x - step)
            K_fd[:, k] = -(plus - T.T @ s.last_forces().ravel()) / (2 * h)
    assert K.shape == (2 * (lat.n_atoms - 6),) * 2
    assert np.abs(K - K_fd).max() < 1e-6 * np.abs(K).max()
    assert np.abs(K - K.T).max() < 1e-10 * np.abs(K).max()


def test_lammps_minimisers_refuse_a_tied_lattice():
    lat = graded_block(8, 20, SUBSTRATE, GRADING)
    with LatticeSession(lat) as s:
        s.hold("bottom")
        assert len(s.free_dofs()) == 2 * (lat.n_atoms - 6 - 3)   # no hanging, no bottom dof
        with pytest.raises(LatticeError, match="cannot keep the 6 hanging nodes"):
            s.minimize()


# -- Newton in the reduced unknowns -------------------------------------------------------------
from fem_vs_lattice.physics.surface import surface_amplitude  # noqa: E402
from lattice.ties import Reduction  # noqa: E402
from lattice.wrinkle import BilayerCompression, mirror_symmetric  # noqa: E402

BILAYER = (2.0, 40.0, 200.0, 4000.0, 2, 40, 40)   # one wrinkle of the paper's bilayer, 40 deep
WRINKLE_GRADING = Grading(fine_rows=16, coarsest_spacing=4, transition_rows=4)


def _wrinkled(grading, strain=None):
    """Onset, and the equilibrium at `strain` (default 1.3 x onset) from the flat state plus a
    smooth wave u_y = 0.3 cos(2 pi (x - 10) / L) exp(-2 pi (H - y) / L) (Newton; the uniform cell
    may end in CG).

    The seed is fixed, not the critical mode: the wrinkles' phase along the cell is neutral on
    the uniform lattice and nearly so on the graded one, and which combination of the critical
    pair ARPACK returns depends on its random start. x = 10 puts the crest midway between two
    columns of the coarsest (spacing 4) elements; from seeds with the crest over a coarse column
    (seen in some runs that took the critical mode) Newton stopped short at largest force 4e-4
    and L-BFGS at 2e-5."""
    with BilayerCompression(*BILAYER, force_tolerance=1e-7, min_style="newton",
                            grading=grading) as cell:
        e_c, _ = cell.critical_strain()
        strain = 1.3 * e_c if strain is None else strain
        X, Y = cell.lattice.positions.T
        k = 2 * np.pi / cell.L
        seed = np.column_stack([0 * X, 0.3 * np.cos(k * (X - 10)) * np.exp(-k * (cell.H - Y))])
        stats = cell.compress_to(strain, cell.flat_state(strain) + seed)
        x = cell.positions()
        residual = Reduction(cell.lattice, cell._free_dofs()).force(cell.session.forces())
        lowest = cell.lowest_modes(x, strain, k=1)[0][0]
        return dict(e_c=e_c, strain=strain, stats=stats, x=x, lattice=cell.lattice,
                    residual=float(np.abs(residual).max()), lowest=lowest,
                    energy=cell.session.energy(), amplitude=surface_amplitude(cell.surface()[2]),
                    atoms=cell.atoms, box=cell.box_length())


@pytest.fixture(scope="module")
def wrinkled_pair():
    uniform = _wrinkled(None)
    return uniform, _wrinkled(WRINKLE_GRADING, uniform["strain"])


def test_newton_brings_a_graded_bilayer_past_onset_to_a_tied_minimum(wrinkled_pair):
    _, graded = wrinkled_pair
    assert graded["atoms"] == 800
    assert graded["stats"].converged
    assert graded["residual"] < 1e-7
    # the minimum keeps its ties and is stable in the reduced unknowns (lowest eigenvalue of
    # T^T K T measured 7e-7)
    off = tie_positions(graded["lattice"], graded["x"], graded["box"]) - graded["x"]
    off[:, 0] -= graded["box"] * np.round(off[:, 0] / graded["box"])   # x wrapped by LAMMPS
    assert np.abs(off).max() < 1e-12
    assert graded["lowest"] > -1e-9
    assert graded["amplitude"] > 1.0


def test_graded_bilayer_wrinkles_as_the_uniform_one(wrinkled_pair):
    uniform, graded = wrinkled_pair
    # measured: onset 0.0230409 against 0.0230319 (+0.039 %), amplitude 1.05863 against
    # 1.05927 (-0.060 %), energy +1.2e-4 relative; 800 atoms against 1640
    assert graded["e_c"] == pytest.approx(uniform["e_c"], rel=1e-3)
    assert graded["amplitude"] == pytest.approx(uniform["amplitude"], rel=2e-3)
    assert graded["energy"] == pytest.approx(uniform["energy"], rel=3e-4)


def test_a_graded_bilayer_refuses_lammps_minimisers():
    with pytest.raises(ValueError, match="Newton only"):
        BilayerCompression(*BILAYER, min_style="cg", grading=WRINKLE_GRADING)


def test_mirror_line_of_a_graded_lattice_is_a_multiple_of_half_its_coarsest_spacing():
    lat = graded_bilayer(24, 20, 2, SUBSTRATE, FILM, Grading(4, 8, 1))
    X, Y = lat.positions.T
    mode = np.column_stack([np.sin(2 * np.pi * (X - 7) / 24), np.cos(2 * np.pi * (X - 7) / 24)])
    sym, c = mirror_symmetric(lat.positions, mode * (Y[:, None] / 20), 24, spacing=8)
    assert c == 8.0   # the crest at x = 7, the nearest multiple of 4
    assert np.abs(sym[:, 1]).max() == pytest.approx(np.cos(2 * np.pi / 24))


# -- a graded block under the adhesive indenter -----------------------------------------------
from lattice.indent import IndentationSession  # noqa: E402

JKR_BLOCK = (2.0, 40.0, 10.0, 0.5, 1.5, 6.0, 40, 24)   # G lam R eps sigma rc L H


def _indented(grading):
    """Contact force and minimiser after relaxing at two depths (gap 1.8, then 1.0 deeper)."""
    with IndentationSession(*JKR_BLOCK, max_depth=6.0, min_style="newton", grading=grading) as s:
        out = []
        for dy in (-4.2, -1.0):
            s.move_indenter(dy)
            _, _, residual, used = s.relax()
            out.append((s.contact_force(), residual, used))
        return s.atoms, out


def test_graded_block_under_the_indenter_relaxes_as_the_uniform_one():
    atoms, uniform = _indented(None)
    graded_atoms, graded = _indented(Grading(fine_rows=12, coarsest_spacing=4, transition_rows=2))
    assert (atoms, graded_atoms) == (1054, 626)
    for (P, _, _), (P_graded, residual, used) in zip(uniform, graded):
        assert used == "newton" and residual <= 1e-6
        # measured: -7.88390 against -7.88389, then -0.80508 against -0.80461
        assert P_graded == pytest.approx(P, rel=1e-3)


def test_a_graded_indentation_block_refuses_lammps_minimisers():
    with pytest.raises(ValueError, match="cannot keep a graded lattice's hanging nodes"):
        IndentationSession(*JKR_BLOCK, max_depth=6.0, min_style="cg", grading=GRADING)


def test_where_newton_stops_short_lbfgs_in_the_reduced_unknowns_finishes_a_tied_lattice():
    grading = Grading(fine_rows=12, coarsest_spacing=4, transition_rows=2)
    forces = {}
    for budget in (100, 1):
        with IndentationSession(*JKR_BLOCK, max_depth=6.0, min_style="newton", grading=grading) as s:
            s.move_indenter(-4.2)
            _, _, residual, used = s.relaxation(newton_iterations=budget)
            assert residual <= 1e-6
            forces[used] = s.contact_force()
            off = tie_positions(s.session.lattice, s.positions()) - s.positions()
            assert np.abs(off).max() < 1e-12
    assert set(forces) == {"newton", "newton+lbfgs"}
    # measured: -7.883886 (Newton, largest force 1.4e-8) and -7.883891 (L-BFGS, 7e-7)
    assert forces["newton+lbfgs"] == pytest.approx(forces["newton"], rel=1e-5)


def test_the_energys_round_off_is_taken_at_the_gross_size_of_its_terms():
    from lattice.newton_min import ENERGY_ROUNDOFF, energy_roundoff
    # every element's improper term carries -G A0: their sum over a graded block is G times its
    # area, whatever the spacings; a bilayer's film counts at its own G
    assert energy_roundoff(graded_block(8, 20, SUBSTRATE, GRADING)) == pytest.approx(ENERGY_ROUNDOFF * 2.0 * 8 * 20)
    film = Material(100.0, 1000.0)
    lat = graded_bilayer(16, 20, 2, SUBSTRATE, film, GRADING)
    assert energy_roundoff(lat) == pytest.approx(ENERGY_ROUNDOFF * (2.0 * 16 * 18 + 100.0 * 16 * 2))


@pytest.mark.parametrize("grading", [None, Grading(fine_rows=12, coarsest_spacing=4, transition_rows=2)],
                         ids=["uniform", "graded"])
def test_the_preconditioned_descent_reaches_newtons_minimum_with_fewer_factorisations(grading):
    # the indenter moved 4.2 at once: the solid snaps into contact (a descent's job)
    found = {}
    for descent in (False, True):
        with IndentationSession(*JKR_BLOCK, max_depth=6.0, min_style="newton", grading=grading) as s:
            s.move_indenter(-4.2)
            _, _, residual, used = s.relaxation(descent=descent)
            assert used == "newton" and residual <= 1e-6
            found[descent] = (s.contact_force(), s.relaxation.counts["factorizations"])
    # measured: -7.8838971 both (uniform), -7.8838857 and -7.8838860 (graded); 23 factorisations
    # by Newton alone, 6 with the descent first
    assert found[True][0] == pytest.approx(found[False][0], rel=1e-6)
    assert found[True][1] <= found[False][1] / 3


@pytest.mark.parametrize("grading", [None, Grading(fine_rows=12, coarsest_spacing=4, transition_rows=2)],
                         ids=["uniform", "graded"])
def test_a_corrector_that_reuses_the_last_minimums_factorisation_reaches_newtons_minimum(grading):
    """The modified Newton corrector (``preconditioner``): from a minimum in adhesive contact, the
    indenter moved back a small depth step; the L-BFGS preconditioned with the last minimum's
    factorisation must land where a fresh Newton run does, and Newton then factorises once, to
    certify the minimum by its inertia."""
    found = {}
    for reuse in (False, True):
        with IndentationSession(*JKR_BLOCK, max_depth=6.0, min_style="newton", grading=grading) as s:
            s.move_indenter(-4.2)
            s.relaxation(descent=True)
            before = s.relaxation.counts["factorizations"]
            factor = s.relaxation.factor_at(s.positions()) if reuse else None
            assert (factor is not None) == reuse              # the minimum's Hessian is positive definite
            s.move_indenter(0.02)                         # a retraction step
            _, _, residual, used = s.relaxation(12, fallback=False, shifts=False, preconditioner=factor)
            assert used == "newton" and residual <= 1e-6
            found[reuse] = (s.contact_force(), s.positions(), s.relaxation.counts["factorizations"] - before)
    assert found[True][0] == pytest.approx(found[False][0], rel=1e-6)
    assert np.abs(found[True][1] - found[False][1]).max() < 1e-5
    # the factorisation at the last minimum and the one that certifies the new one
    assert found[True][2] == 2 < found[False][2]


def test_the_reusing_corrector_is_only_the_fail_fast_one():
    with IndentationSession(*JKR_BLOCK, max_depth=6.0, min_style="newton") as s:
        s.move_indenter(-4.2)
        s.relaxation(descent=True)
        factor = s.relaxation.factor_at(s.positions())
        s.move_indenter(0.02)
        with pytest.raises(ValueError, match="a preconditioner is the fail-fast corrector's"):
            s.relaxation(12, preconditioner=factor)
