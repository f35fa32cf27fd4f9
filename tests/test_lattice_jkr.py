"""Lattice indentation of a rigid adhesive cylinder in LAMMPS (paper Sec. 4): the indenter force is
the paper's, only indenter-solid pairs act, and the path shows pull-in and a tensile pull-off."""
import numpy as np
import pytest

from lattice.indent import DepthSteps, IndentationSession, indent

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
    # the path's pull-off test reads it (lattice.depth_path): lj/cut with pair_modify shift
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
    out = indent(G, LAM, 20.0, EPS, SIGMA, RC, 46, 24, max_depth=4.5, force_tolerance=1e-5,
                 steps=DepthSteps(initial=0.5, min=0.05, max=0.5, max_force_change=3.0,
                                  max_force_deviation=2.0),
                 dump_path=dump)
    assert out["complete"]
    pull_in = [j for j in out["jumps"] if j["kind"] == "pull-in"]
    assert len(pull_in) == 1 and pull_in[0]["phase"] == "approach"
    # a sudden attraction: the force drops by several times its value before the jump
    assert pull_in[0]["force_after"] < pull_in[0]["force_before"] - 3.0
    pull_off = [j for j in out["jumps"] if j["kind"] == "pull-off"]
    assert len(pull_off) == 1 and pull_off[0]["phase"] == "retraction"
    # tensile before, (almost) nothing after
    assert pull_off[0]["force_before"] < -5.0 and abs(pull_off[0]["force_after"]) < 1.0
    assert out["pull_off_force"] > 5.0
    assert out["pull_off_depth"] < out["parameters"]["max_depth"]
    # one dump frame per snapshot, every atom in each
    frames = dump.read_text().count("ITEM: TIMESTEP")
    assert frames == len(out["snapshots"]) >= 4
    assert len(out["surfaces"]) == len(out["curve"]["depth"])


def test_forces_at_fixed_positions_are_the_same_at_every_evaluation(pressed):
    # LAMMPS's `run` clears only the `atom_modify first` group's forces: the session clears the rest
    first = pressed.session.forces()
    assert np.abs(first).max() > 1.0
    assert np.array_equal(pressed.session.forces(), first)


def test_newton_and_cg_reach_the_same_pull_off_and_jumps_newton_with_far_fewer_evaluations():
    runs = {ms: indent(G, LAM, 10.0, EPS, SIGMA, RC, 34, 14, max_depth=4.0, force_tolerance=1e-5,
                       steps=DepthSteps(initial=0.5, min=0.05, max=0.5, max_force_change=3.0,
                                        max_force_deviation=2.0),
                       min_style=ms, keep_surfaces=False)
            for ms in ("newton", "cg")}
    newton, cg = runs["newton"], runs["cg"]
    # measured: 10.903885 and 10.903887 (tolerance 1e-5 on the forces), jumps at the same depths
    assert newton["pull_off_force"] == pytest.approx(cg["pull_off_force"], rel=1e-5)
    assert newton["pull_off_force"] > 5.0
    assert [j["kind"] for j in newton["jumps"]] == [j["kind"] for j in cg["jumps"]]
    assert np.allclose([j["depth"] for j in newton["jumps"]], [j["depth"] for j in cg["jumps"]],
                       atol=1e-5)
    # the same equilibria all along (the same steps accepted)
    assert newton["curve"]["depth"] == pytest.approx(cg["curve"]["depth"], abs=1e-5)
    assert newton["curve"]["force"] == pytest.approx(cg["curve"]["force"], abs=1e-3)
    # every step a Newton minimum (positive definite Hessian), in 1623 evaluations against 13537
    assert newton["relaxations"]["cg_fallbacks"] == 0
    assert newton["force_evaluations_total"] < 0.25 * cg["force_evaluations_total"]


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
    with pytest.raises(ValueError, match="min <= initial <= max"):
        indent(G, LAM, 20.0, EPS, SIGMA, RC, 60, 30, steps=DepthSteps(initial=1.0, max=0.5))
    with pytest.raises(ValueError, match="min_style must be one of"):
        IndentationSession(G, LAM, 20.0, EPS, SIGMA, RC, 60, 30, min_style="fire")


class _HystereticContact:
    """A stand-in session for `follow_depth_path`: one indenter atom, and one solid atom whose
    height (0 or 1) is the branch, so that a rejected trial is undone with the positions. A
    two-branch force law with the hysteresis of adhesion: out of contact P = -0.1 d (weak
    attraction), in contact P = 10 (d - 2) + 0.1. Contact is made at d >= 1.5 and lost at
    d < 0.5, so P jumps by -4.75 on approach and by +14.85 on retraction."""

    indenter, solid = np.array([1]), np.array([0])
    indenter0 = np.array([[0.0, 10.0]])
    arc_top, rc = 0.0, 1.0

    def __init__(self):
        self.x = np.array([[0.0, 0.0], [0.0, 10.0]])

    def positions(self):
        return self.x.copy()

    def set_positions(self, x):
        self.x = np.array(x, float)

    def depth(self, x):
        return float(10.0 - x[1, 1])

    def relax(self):
        d, attached = self.depth(self.x), self.x[0, 1] > 0.5
        self.x[0, 1] = float(d >= 0.5 if attached else d >= 1.5)
        return 1, 0, 0.0, "exact"

    def contact_force(self):
        d = self.depth(self.x)
        return 10.0 * (d - 2.0) + 0.1 if self.x[0, 1] > 0.5 else -0.1 * d

    def adhesion_energy(self):
        return -10.0 if self.x[0, 1] > 0.5 else -0.05 * self.depth(self.x)

    def solid_difference(self, a, b):
        return a[self.solid] - b[self.solid]


class _TwoWrinkles(_HystereticContact):
    """The stand-in with two wrinkles (the solid atom's height 0, 1 or 2 is the number attached):
    both snap on at d >= 1.5; on retraction one lets go below d = 1, the other below d = 0.3.
    With one attached P = 20 (d - 1): just after the first release the force is near zero,
    though a wrinkle still adheres (energy -5 of the -10 of two), and it turns more tensile
    (-14 at d = 0.3) than with both (-9.9 at d = 1)."""

    def relax(self):
        d, n = self.depth(self.x), round(self.x[0, 1])
        if n == 0:
            n = 2 if d >= 1.5 else 0
        elif n == 2 and d < 1.0:
            n = 1
        if n == 1 and d < 0.3:
            n = 0
        self.x[0, 1] = float(n)
        return 1, 0, 0.0, "exact"

    def contact_force(self):
        d, n = self.depth(self.x), round(self.x[0, 1])
        return {2: 10.0 * (d - 2.0) + 0.1, 1: 20.0 * (d - 1.0), 0: -0.1 * d}[n]

    def adhesion_energy(self):
        return {2: -10.0, 1: -5.0, 0: -0.05 * self.depth(self.x)}[round(self.x[0, 1])]


def test_depth_path_marks_pull_in_and_pull_off_jumps_at_the_smallest_step():
    from lattice.depth_path import follow_depth_path

    steps = DepthSteps(initial=0.25, min=0.01, max=0.5, max_force_change=2.0)
    recorded = []
    path = follow_depth_path(_HystereticContact(), steps, max_depth=3.0, record=recorded.append)
    assert [s.depth for s in recorded] == path.depth
    pull_in, pull_off = path.jumps
    assert pull_in["phase"] == "approach" and pull_off["phase"] == "retraction"
    # each jump is found within the smallest step of the branch's end
    assert pull_in["depth_before"] < 1.5 <= pull_in["depth"] < 1.5 + steps.min + 1e-9
    assert pull_in["force_after"] - pull_in["force_before"] == pytest.approx(-4.75, abs=0.15)
    assert pull_off["depth"] < 0.5 <= pull_off["depth_before"] < 0.5 + steps.min + 1e-9
    assert pull_off["force_after"] - pull_off["force_before"] == pytest.approx(14.85, abs=0.15)
    # the path turns at max_depth, stops at detachment, and cut steps near both jumps
    assert max(path.depth) == pytest.approx(3.0) and path.depth[-1] == pull_off["depth"]
    assert path.rejected["approach"] > 0 and path.rejected["retraction"] > 0
    assert min(path.force) == pytest.approx(10.0 * (0.5 - 2.0) + 0.1, abs=10 * steps.min)


def test_depth_path_goes_on_while_a_wrinkle_still_adheres_after_the_force_passes_zero():
    # the force-only test stopped right after the first release (|P| = 0.2 < 5 % of 9.9) and
    # gave pull-off 9.9; the adhesion energy (still half its largest) keeps the path going
    from lattice.depth_path import follow_depth_path

    steps = DepthSteps(initial=0.25, min=0.01, max=0.5, max_force_change=2.0)
    path = follow_depth_path(_TwoWrinkles(), steps, max_depth=3.0, record=lambda s: None)
    releases = [j for j in path.jumps if j["phase"] == "retraction"]
    assert len(releases) == 2
    assert releases[0]["depth"] < 1.0 <= releases[0]["depth_before"]
    assert releases[1]["depth"] < 0.3 <= releases[1]["depth_before"]
    assert path.depth[-1] == releases[1]["depth"]
    assert -min(path.force) == pytest.approx(14.0, abs=20 * steps.min)
    assert abs(path.adhesion_energy[-1]) < 0.05 * 10.0
