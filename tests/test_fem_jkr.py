"""FEM adhesive cylinder (paper Sec. 4): the adhesion term is the derivative of its energy, the
indentation shows pull-in and pull-off, pull-off follows Eq. 5, the no-adhesion limit is Hertz."""
import numpy as np
import pytest

from fem import NeoHookean, Solid, graded_rectangle
from fem.adhesion_term import CylinderAdhesion, circle_gap
from fem.indent import IndentationMesh
from fem_vs_lattice.physics.adhesion import gap_to_cylinder, lattice_adhesion_law
from fem_vs_lattice.physics.contact import contact_edge_gap, contact_half_width
from fem_vs_lattice.paths.indentation import depth_controls, fem_indentation
from fem_vs_lattice.physics.references import jkr_force, jkr_pull_off_contact_radius, jkr_pull_off_force

LAW = lattice_adhesion_law(0.5, 1.5, 6.0)


def adhesion_on_a_block(law=LAW, R=15.0, gap=1.2, n_quadrature=6):
    """A small block whose top surface sits in the range of the law (repulsive core and
    attractive tail both sampled once the surface is perturbed)."""
    body = graded_rectangle(30.0, 20.0, surface_size=2.0, contact_zone=(0.0, 10.0), contact_size=0.7,
                            growth=1.3)
    solid = Solid(body, NeoHookean(2.0, 40.0))
    term = CylinderAdhesion(solid, law, R, lambda t: np.array([0.0, 20.0 + gap + R - t]),
                            n_quadrature=n_quadrature, gap_function=gap_to_cylinder)
    u = 0.2 * np.random.default_rng(0).standard_normal(solid.n_u)
    return solid, term, u


@pytest.mark.parametrize("tangent", ["exact", "convex"])
def test_adhesion_gradient_and_hessian_match_finite_differences(tangent):
    solid, term, u = adhesion_on_a_block()
    t, h = 0.3, 1e-6
    gaps = term.gap_function(term.points(u), term.center(t), term.radius, hessian=False)[0]
    assert gaps.min() < LAW.equilibrium_gap < 3.0 < gaps.max()      # both sides of the well
    grad, hess = term.derivatives(u, t)
    rng = np.random.default_rng(1)
    for _ in range(3):
        v = rng.standard_normal(solid.n_u)
        slope = (term.energy(u + h * v, t) - term.energy(u - h * v, t)) / (2 * h)
        assert grad @ v == pytest.approx(slope, rel=1e-6)
        if tangent == "exact":
            fd = (term.derivatives(u + h * v, t)[0] - term.derivatives(u - h * v, t)[0]) / (2 * h)
            assert np.abs(hess @ v - fd).max() < 1e-6 * np.abs(fd).max()
    assert abs(hess - hess.T).max() < 1e-12 * abs(hess).max()
    if tangent == "convex":
        term.tangent = "convex"
        convex = term.derivatives(u, t)[1].toarray()
        assert np.linalg.eigvalsh(convex).min() > -1e-10 * np.abs(convex).max()
        assert np.linalg.eigvalsh(hess.toarray()).min() < 0          # the exact one is not


def test_indenter_force_is_the_depth_derivative_of_the_adhesion_energy():
    """P = dE_adh/dd at fixed u (the centre moves down by d): the force is the work conjugate."""
    _, term, u = adhesion_on_a_block()
    t, h = 0.3, 1e-6
    force = term.indenter_force(u, t)
    assert force[1] == pytest.approx((term.energy(u, t + h) - term.energy(u, t - h)) / (2 * h), rel=1e-6)


def test_default_gap_is_the_shared_gap_to_cylinder():
    pts = np.random.default_rng(2).uniform(-30, 30, size=(50, 2))
    for a, b in zip(circle_gap(pts, (1.0, 40.0), 25.0, hessian=True),
                    gap_to_cylinder(pts, (1.0, 40.0), 25.0, hessian=True)):
        assert np.allclose(a, b, rtol=0, atol=1e-14)


def test_eight_gauss_points_per_unit_facet_resolve_the_law():
    """Flat surface at the equilibrium gap under R = 20 (the sharpest indenter of the project):
    energy and force with 8 points per facet of size 1 agree with 32 points to 1e-5."""
    body = graded_rectangle(30.0, 20.0, surface_size=2.0, contact_zone=(0.0, 15.0), contact_size=1.0)
    solid = Solid(body, NeoHookean(2.0, 40.0))
    terms = [CylinderAdhesion(solid, LAW, 20.0, lambda t: np.array([0.0, 20.0 + LAW.equilibrium_gap + 20.0]),
                              n_quadrature=n) for n in (8, 32)]
    u = np.zeros(solid.n_u)
    assert terms[0].energy(u, 0.0) == pytest.approx(terms[1].energy(u, 0.0), rel=1e-5)
    assert terms[0].indenter_force(u, 0.0)[1] == pytest.approx(terms[1].indenter_force(u, 0.0)[1], rel=1e-5)


# ------------------------------------------------------------------ a small indentation cycle
SMALL = dict(G=2.0, lam=40.0, R=50.0, L=100.0, H=50.0)


@pytest.fixture(scope="module")
def small_cycle():
    edge = contact_edge_gap(LAW)
    return fem_indentation(SMALL["G"], SMALL["lam"], SMALL["R"], LAW, SMALL["L"], SMALL["H"], max_depth=4.5,
                  mesh=IndentationMesh(contact_zone=25.0, surface_size=5.0),
                  controls=depth_controls("fem", gamma=LAW.gamma, max_force_change=3.0),
                  contact_half_width=contact_half_width, contact_edge_gap=edge,
                  gap_function=gap_to_cylinder)


def test_small_indentation_shows_pull_in_and_pull_off(small_cycle):
    r = small_cycle
    phases = [j["phase"] for j in r["jumps"]]
    assert phases == ["approach", "retraction"]                     # one jump each way
    pull_in, pull_off = r["jumps"]
    assert pull_in["force_after"] < pull_in["force_before"] < 0     # jump into tensile contact
    assert pull_off["force_before"] < 0 and abs(pull_off["force_after"]) < 0.05 * r["pull_off_force"]
    assert r["pull_off_force"] > 0 and r["pull_off_depth"] < r["pull_in_depth"]   # hysteresis
    assert r["complete"] and r["min_J"] > 0 and not any(r["curve"]["unstable_directions"])
    assert np.all(np.isfinite(r["curve"]["force"]))


def test_small_pull_off_follows_eq5_and_eq6(small_cycle):
    """R = 50 on a 100 x 50 block. Measured: |P| 1.2 % above Eq. 5, a_cr 3 % above Eq. 6 (on a
    120 x 60 block: +0.6 %, -2.6 %); a_cr is the sensitive one, P(a) being flat at its minimum.
    The finite range of the law and the small block account for it; 10 % leaves room for mesh and
    step settings (R = 200 on the paper domain: -1.1 % and +1.6 %)."""
    r = small_cycle
    assert r["pull_off_force"] == pytest.approx(jkr_pull_off_force(SMALL["G"], SMALL["R"], LAW.gamma), rel=0.10)
    assert r["pull_off_contact_radius"] == pytest.approx(
        jkr_pull_off_contact_radius(SMALL["G"], SMALL["R"], LAW.gamma), rel=0.10)


class RepulsiveCore:
    """The lattice law without its attractive well (shifted by gamma, cut at the equilibrium
    gap): no adhesion, the same stiff repulsive wall."""

    def __init__(self, law):
        self.law, self.rc, self.equilibrium_gap = law, law.equilibrium_gap, law.equilibrium_gap

    def evaluate(self, g):
        phi, traction, stiffness = self.law.evaluate(g)
        inside = np.asarray(g) < self.equilibrium_gap
        return (np.where(inside, phi + self.law.gamma, 0.0), np.where(inside, traction, 0.0),
                np.where(inside, stiffness, 0.0))


def test_without_adhesion_force_follows_hertz():
    """No adhesion: P = pi G a^2 / R, the first term of Eq. 4 (incompressible: lam = 500 G). The
    edge of a non-adhesive contact is where the traction vanishes (gap = g_eq). Measured on a
    600 x 300 block: 3 % below at a = 10, 0.2 % at a = 25; the compliance of the repulsive wall
    (about 0.02 at these pressures) shifts the edge by a fixed amount, a relative error ~ 1/a."""
    G, R = 2.0, 100.0
    law = RepulsiveCore(LAW)
    r = fem_indentation(G, 500 * G, R, law, 600.0, 300.0, max_depth=12.0, retract_to=12.0,
               mesh=IndentationMesh(contact_zone=35.0, surface_size=5.0),
               controls=depth_controls("fem", initial=0.5, max=1.0, max_force_change=3.0, max_energy_change=10.0),
               contact_half_width=contact_half_width, contact_edge_gap=law.equilibrium_gap,
               gap_function=gap_to_cylinder)
    a, P = np.array(r["curve"]["contact_radius"]), np.array(r["curve"]["force"])
    assert not r["jumps"] and np.all(P >= 0)
    loaded = a > 15.0
    assert loaded.sum() >= 4
    assert np.allclose(P[loaded], jkr_force(a[loaded], G, R, 0.0), rtol=0.03)


@pytest.mark.slow
def test_half_model_equals_the_full_model(small_cycle):
    """Mirror symmetry is exact: the full block gives the same curve as the half block."""
    edge = contact_edge_gap(LAW)
    full = fem_indentation(SMALL["G"], SMALL["lam"], SMALL["R"], LAW, SMALL["L"], SMALL["H"], max_depth=4.5,
                  symmetric=False, mesh=IndentationMesh(contact_zone=25.0, surface_size=5.0),
                  controls=depth_controls("fem", gamma=LAW.gamma, max_force_change=3.0),
                  contact_half_width=contact_half_width, contact_edge_gap=edge, gap_function=gap_to_cylinder)
    assert full["pull_off_force"] == pytest.approx(small_cycle["pull_off_force"], rel=2e-3)
    assert full["pull_in_depth"] == pytest.approx(small_cycle["pull_in_depth"], abs=0.03)


def test_p1_elements_pull_off_harder_than_p2_on_the_same_mesh(small_cycle):
    """Element order (the ladder's rungs): linear displacement elements are stiffer than the
    Taylor-Hood P2/P1 pair on the same mesh (volumetric locking at lam = 20 G), and
    the pull-off force grows with the stiffness (Eq. 5: x E*^(1/3)). Measured on this mesh: P1
    6.0 % above P2 at contact size 1 (ladder-jkr.json, against the converged P2: 3.6 % at
    contact size 0.5, 1.9 % at 0.125)."""
    p1 = fem_indentation(SMALL["G"], SMALL["lam"], SMALL["R"], LAW, SMALL["L"], SMALL["H"], max_depth=4.5,
                mesh=IndentationMesh(contact_zone=25.0, surface_size=5.0),
                controls=depth_controls("fem", gamma=LAW.gamma, max_force_change=3.0), formulation="displacement", degree=1,
                gap_function=gap_to_cylinder, keep_surfaces=False, contact_edge_gap=contact_edge_gap(LAW))
    assert p1["complete"]
    assert p1["mesh"]["n_unknowns"] < 0.5 * small_cycle["mesh"]["n_unknowns"]
    assert 1.03 < p1["pull_off_force"] / small_cycle["pull_off_force"] < 1.09
