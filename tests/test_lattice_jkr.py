"""Lattice indentation of a rigid adhesive cylinder in LAMMPS (paper Sec. 4): the indenter force is
the paper's, only indenter-solid pairs act, and the path shows pull-in and a tensile pull-off."""
import numpy as np
import pytest

from fem_vs_lattice.paths.indentation import depth_controls, lattice_indentation
from lattice.indent import IndentationSession

G, LAM, EPS, SIGMA, RC = 2.0, 40.0, 0.5, 1.5, 6.0


def _lj_force_on_indenter(indenter, solid, eps=EPS, sigma=SIGMA, rc=RC):
    """Total force on the indenter from every indenter-solid pair, summed in numpy."""
    d = indenter[:, None, :] - solid[None, :, :]
    r = np.hypot(d[..., 0], d[..., 1])
    inside = r < rc
    sr6 = (sigma / np.where(inside, r, 1.0)) ** 6
    magnitude = np.where(inside, 24.0 * eps * (2.0 * sr6 * sr6 - sr6) / np.where(inside, r, 1.0), 0.0)
    return np.einsum("ij,ijk->k", magnitude / np.where(inside, r, 1.0), d)


@pytest.fixture(scope="module")
def pressed():
    """A perturbed block with the indenter 1.8 above the surface: strong repulsion and attraction."""
    s = IndentationSession(G, LAM, 10.0, EPS, SIGMA, RC, 40, 20, max_depth=6.0)
    s.move_indenter(-4.2)
    x = s.positions()
    rng = np.random.default_rng(5)
    x[s.solid] += 0.1 * rng.standard_normal((len(s.solid), 2))
    s.set_positions(x)
    yield s
    s.close()


def test_the_indenter_force_is_the_sum_of_the_pair_forces(pressed):
    s = pressed
    x = s.positions()
    expected = _lj_force_on_indenter(x[s.model.indenter], x[s.solid])
    assert abs(expected[1]) > 1.0
    assert np.allclose(s.force(), expected, rtol=1e-10, atol=1e-12)


def test_the_adhesion_energy_is_the_sum_of_the_shifted_pair_energies(pressed):
    # the path's pull-off test reads it (fem_vs_lattice.paths.measures.detached): lj/cut with pair_modify shift
    s = pressed
    s.set_positions(s.positions())        # an evaluation at these positions
    x = s.positions()
    d = x[s.model.indenter][:, None, :] - x[s.solid][None, :, :]
    r = np.hypot(d[..., 0], d[..., 1])
    lj = lambda r: 4.0 * EPS * ((SIGMA / r) ** 12 - (SIGMA / r) ** 6)
    expected = float(np.sum(np.where(r < RC, lj(np.minimum(r, RC)) - lj(RC), 0.0)))
    assert abs(expected) > 1.0
    assert s.adhesion_energy() == pytest.approx(expected, rel=1e-10)


def test_newtons_third_law_the_solid_feels_minus_the_indenter_force(pressed):
    s = pressed
    s.session.define_group("solid", s.solid + 1)
    s.session.commands("compute solid_pair solid group/group indenter", "run 0 post no")
    on_solid = s.session.lmp.numpy.extract_compute("solid_pair", 0, 1)[:2]
    assert np.allclose(on_solid, -s.force(), rtol=1e-10, atol=1e-12)


def test_with_the_indenter_out_of_range_the_force_is_exactly_zero():
    with IndentationSession(G, LAM, 20.0, EPS, SIGMA, RC, 60, 30, initial_gap=RC + 0.01,
                            max_depth=6.0) as s:
        s.relax()
        assert s.force()[1] == 0.0
        x = s.positions()
        assert np.array_equal(x[s.solid], s.model.lattice.positions[s.solid])


def test_approach_jumps_to_contact_and_retraction_pulls_off_under_tension(tmp_path):
    dump = tmp_path / "jkr.dump"
    out = lattice_indentation(G, LAM, 20.0, EPS, SIGMA, RC, 46, 24, max_depth=4.5, force_tolerance=1e-5,
                              controls=depth_controls("lattice", initial=0.5, tolerance=0.05, max=0.5,
                                                      max_force_change=3.0),
                              dump_path=str(dump))
    assert out["complete"]
    approach = [j for j in out["jumps"] if j["phase"] == "approach"]
    retraction = [j for j in out["jumps"] if j["phase"] == "retraction"]
    # pull-in: a sudden attraction, the force drops by several times its value before the jump
    pull_in = min(approach, key=lambda j: j["force_after"] - j["force_before"])
    assert pull_in["force_after"] < pull_in["force_before"] - 3.0
    # pull-off: the last retraction jump, tensile before, (almost) nothing after
    pull_off = retraction[-1]
    assert pull_off["force_before"] < -5.0 and abs(pull_off["force_after"]) < 1.0
    assert out["pull_off_force"] > 5.0
    assert out["pull_off_depth"] < 4.5
    # one dump frame per snapshot, every atom in each
    frames = dump.read_text().count("ITEM: TIMESTEP")
    assert frames == len(out["snapshots"]) >= 4
    assert len(out["surfaces"]) == len(out["curve"]["depth"])
    # every point a stable minimum
    assert not any(out["curve"]["unstable_directions"])


def test_forces_at_fixed_positions_are_the_same_at_every_evaluation(pressed):
    # LAMMPS's `run` clears only the `atom_modify first` group's forces: the session clears the rest
    first = pressed.session.forces()
    assert np.abs(first).max() > 1.0
    assert np.array_equal(pressed.session.forces(), first)


def test_newton_and_cg_reach_the_same_pull_off_newton_with_far_fewer_evaluations():
    runs = {ms: lattice_indentation(G, LAM, 10.0, EPS, SIGMA, RC, 34, 14, max_depth=4.0, force_tolerance=1e-5,
                                    min_style=ms, keep_surfaces=False)
            for ms in ("newton", "cg")}
    newton, cg = runs["newton"], runs["cg"]
    assert newton["pull_off_force"] == pytest.approx(cg["pull_off_force"], rel=1e-3)
    assert newton["pull_off_force"] > 5.0
    # every point a Newton minimum (positive definite Hessian), far fewer evaluations than CG's
    assert newton["solver_counts"]["cg_fallbacks"] == 0
    assert newton["solver_counts"]["evaluations"] < 0.25 * cg["solver_counts"]["evaluations"]


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="too small for the lattice"):
        IndentationSession(G, LAM, 1.5, EPS, SIGMA, RC, 60, 30)
    with pytest.raises(ValueError, match="does not fit the block"):
        IndentationSession(G, LAM, 200.0, EPS, SIGMA, RC, 60, 30, max_depth=6.0)
    with pytest.raises(ValueError, match="too small for the depth"):
        IndentationSession(G, LAM, 20.0, EPS, SIGMA, RC, 60, 20, max_depth=9.0)
    with pytest.raises(ValueError, match="L must be even"):
        IndentationSession(G, LAM, 20.0, EPS, SIGMA, RC, 61, 30)
    with pytest.raises(ValueError, match="whole number of lattice spacings"):
        IndentationSession(G, LAM, 20.0, EPS, SIGMA, RC, 60.5, 30)
    with pytest.raises(ValueError, match="eps must be a positive"):
        IndentationSession(G, LAM, 20.0, 0.0, SIGMA, RC, 60, 30)
    with pytest.raises(ValueError, match="tolerance <= initial <= max"):
        lattice_indentation(G, LAM, 20.0, EPS, SIGMA, RC, 60, 30, max_depth=6.0,
                            controls=depth_controls("lattice", initial=1.0, max=0.5))
    with pytest.raises(ValueError, match="min_style must be one of"):
        IndentationSession(G, LAM, 20.0, EPS, SIGMA, RC, 60, 30, min_style="fire")


def test_the_depth_tangent_is_the_rate_of_change_of_the_equilibrium_with_the_depth():
    """The Euler predictor after a jump (`IndenterRelaxation.depth_tangent`): K dx = -H_pair e_y
    in the free unknowns. It must match the difference of two relaxed equilibria a small depth
    step apart, to first order in the step, at a state in adhesive contact."""
    with IndentationSession(G, LAM, 10.0, EPS, SIGMA, RC, 40, 20, max_depth=6.0, force_tolerance=1e-10,
                            min_style="newton") as s:
        s.move_indenter(-5.5)                       # 0.5 into the surface from the start gap of 6
        s.relax()
        x0 = s.positions()
        assert abs(s.contact_force()) > 0.1
        tangent = s.relaxation.depth_tangent(x0)
        errors = []
        for h in (2e-3, 1e-3):
            s.set_positions(x0)
            s.move_indenter(-h)
            s.relax()
            secant = (s.positions() - x0)[s.solid] / h
            errors.append(np.abs(secant - tangent[s.solid]).max())
        assert np.abs(tangent[s.solid]).max() > 0.5          # atoms under the indenter follow it
        assert errors[1] < 0.6 * errors[0] and errors[1] < 1e-2 * np.abs(tangent[s.solid]).max()
