"""The Newton solver: consistent tangent, energy descent, step cutting, failure, stability."""
import numpy as np
import pytest
import scipy.sparse as sp

from fem import (Constraints, EnergyTerm, LinearLoad, NeoHookean, NewtonOptions, NewtonSolver,
                 Solid, SolverFailed, State, StepRecord, rectangle)
from fem_vs_lattice.physics.references import uniaxial_plane_strain


class QuarticSurfaceSpring(EnergyTerm):
    """E = k/4 sum_top (y_deformed - c)^4: a nonlinear term on the deformed top surface."""

    def __init__(self, solid, k, c):
        self.dofs = solid.node_dofs(solid.boundary_nodes("top"), 1)
        self.y0 = solid.node_positions[solid.boundary_nodes("top"), 1]
        self.k, self.c, self.n = k, c, solid.n_u

    def energy(self, u, t):
        return 0.25 * self.k * np.sum((self.y0 + u[self.dofs] - self.c) ** 4)

    def derivatives(self, u, t):
        s = self.y0 + u[self.dofs] - self.c
        g = np.zeros(self.n)
        g[self.dofs] = self.k * s**3
        H = sp.csr_matrix((3 * self.k * s**2, (self.dofs, self.dofs)), shape=(self.n, self.n))
        return g, H


def bilayer_solid(formulation, degree=2):
    body = rectangle(1.0, 1.0, 3, 4, film_thickness=0.5)
    mats = {"substrate": NeoHookean(2.0, 40.0), "film": NeoHookean(20.0, 4000.0)}
    return Solid(body, mats, formulation=formulation, degree=degree)


def uniaxial_solver(lam, stretch, options=None, n=4, formulation="mixed"):
    solid = Solid(rectangle(1.0, 1.0, n, n), NeoHookean(2.0, lam), formulation=formulation)
    c = Constraints(solid.n_u)
    c.fix(solid.node_dofs(solid.boundary_nodes("left"), 0), 0.0)
    c.fix(solid.node_dofs(solid.boundary_nodes("right"), 0), lambda t: t * (stretch - 1.0))
    c.fix(solid.node_dofs(solid.nodes_where(lambda x, y: (x == 0) & (y == 0)), 1), 0.0)
    return NewtonSolver(solid, c, options=options)


@pytest.mark.parametrize("formulation, degree", [("mixed", 2), ("displacement", 2), ("displacement", 1)])
def test_residual_and_tangent_are_derivatives_of_the_energy(formulation, degree):
    rng = np.random.default_rng(4)
    solid = bilayer_solid(formulation, degree)
    c = Constraints(solid.n_u)
    c.fix(solid.node_dofs(solid.boundary_nodes("bottom")), 0.0)
    spring = QuarticSurfaceSpring(solid, k=3.0, c=1.3)
    solver = NewtonSolver(solid, c, terms=[spring])
    z = 0.01 * rng.standard_normal(solver.n_free_u)
    u = c.expand(z, 1.0)
    assert solid.min_jacobian(u) > 0.5
    p = solid.pressure_for(u) + 0.3 * rng.standard_normal(solid.n_p)   # off the stationary p too
    state = State(1.0, u, p)
    E, R, K, _ = solver._evaluate(state)

    def total(x):
        zz, pp = x[:solver.n_free_u], x[solver.n_free_u:]
        st = State(1.0, c.expand(zz, 1.0), pp)
        return solid.energy(st.u, st.p) + spring.energy(st.u, 1.0)

    def gradient(x):
        zz, pp = x[:solver.n_free_u], x[solver.n_free_u:]
        return solver._evaluate(State(1.0, c.expand(zz, 1.0), pp), order=1)[1]

    x0 = np.concatenate([z, p])
    assert E == pytest.approx(total(x0), rel=1e-13)
    h = 1e-6
    for _ in range(3):
        v = rng.standard_normal(x0.size)
        fd_slope = (total(x0 + h * v) - total(x0 - h * v)) / (2 * h)
        assert R @ v == pytest.approx(fd_slope, rel=1e-6, abs=1e-8)
        fd_hess = (gradient(x0 + h * v) - gradient(x0 - h * v)) / (2 * h)
        assert np.allclose(K @ v, fd_hess, rtol=1e-5, atol=1e-5 * np.abs(fd_hess).max())
    assert abs(K - K.T).max() < 1e-10 * abs(K).max()


def test_too_large_load_step_is_cut_and_completed():
    # one load step to 40 % compression of a nearly incompressible block (lam/G = 1e5) with
    # only 2 Newton iterations allowed per step: it fails, is cut, and the path is completed
    solver = uniaxial_solver(2e5, 0.6, NewtonOptions(max_iterations=2))
    sol = solver.solve()
    assert not sol.steps[1].accepted and sol.steps[1].t1 == 1.0
    assert sol.n_cuts >= 1 and sol.state.t == 1.0
    f = solver.internal_force(sol.state)
    stress = f[solver.solid.node_dofs(solver.solid.boundary_nodes("right"), 0)].sum()
    assert stress == pytest.approx(uniaxial_plane_strain(2.0, 2e5, 0.6)["nominal_stress"], rel=1e-8)


def test_a_step_that_would_invert_elements_is_cut_not_accepted():
    # without the tangent predictor the first trial moves only the loaded edge, by as much as
    # the last column of elements is wide: J <= 0 there, so the step is cut
    solver = uniaxial_solver(40.0, 0.75, NewtonOptions(predictor="none"))
    sol = solver.solve(keep_states=True)
    failed = [s for s in sol.steps if not s.accepted]
    assert failed and all("J <= 0" in s.reason for s in failed)
    for state in sol.states:            # every accepted state is admissible at every q-point
        assert solver.solid.min_jacobian(state.u) > 0
    assert all(s.min_J > 0 for s in sol.accepted_steps)
    assert sol.state.t == 1.0
    assert solver.unstable_directions(sol.state) == 0     # it ends on a stable equilibrium


def test_line_search_decreases_the_energy_of_a_stiff_displacement_only_problem():
    # displacement-only P2 at lam/G = 1e5: the penalty-like energy valley forces the line
    # search to backtrack; every accepted iterate lowers the energy and the answer is exact
    solver = uniaxial_solver(2e5, 0.7, formulation="displacement")
    sol = solver.solve()
    assert any(a < 1.0 for s in sol.accepted_steps for a in s.step_lengths)
    for step in sol.accepted_steps:
        E = np.array(step.energies)
        assert np.all(np.diff(E) <= 1e-9 * np.abs(E).max())
    f = solver.internal_force(sol.state)
    stress = f[solver.solid.node_dofs(solver.solid.boundary_nodes("right"), 0)].sum()
    assert stress == pytest.approx(uniaxial_plane_strain(2.0, 2e5, 0.7)["nominal_stress"], rel=1e-8)


def test_unsolvable_problem_raises_solver_failed_with_the_last_converged_state():
    solver = uniaxial_solver(40.0, 0.5, NewtonOptions(predictor="none", max_cuts=1))
    with pytest.raises(SolverFailed) as info:
        solver.solve()
    err = info.value
    assert err.t_reached == 0.0 and err.last_state.t == 0.0
    assert np.all(np.isfinite(err.last_state.u)) and np.allclose(err.last_state.u[1::2], 0.0)
    assert len(err.history) >= 2 and not err.history[-1].accepted
    assert "J <= 0" in err.history[-1].reason

    solver = uniaxial_solver(40.0, 0.7, NewtonOptions(max_iterations=1, max_cuts=3))
    with pytest.raises(SolverFailed, match="consecutive cuts") as info:
        solver.solve()
    assert all(len(s.residuals) <= 2 for s in info.value.history)
    assert all(np.all(np.isfinite(s.residuals)) for s in info.value.history)


def _homogeneous_half_stretch(solid):
    """The exact homogeneous state at stretch 0.5 (an equilibrium, unstable on this mesh)."""
    ref = uniaxial_plane_strain(2.0, 40.0, 0.5)
    X = solid.node_positions
    u = np.zeros(solid.n_u)
    u[0::2] = -0.5 * X[:, 0]
    u[1::2] = (ref["lateral_stretch"] - 1.0) * X[:, 1]
    return State(1.0, u, solid.pressure_for(u))


def test_lowest_modes_are_the_eigenvalues_of_the_schur_complement():
    solver = uniaxial_solver(40.0, 0.5)
    solid = solver.solid
    state = _homogeneous_half_stretch(solid)
    omega, modes = solver.lowest_modes(state, k=3)
    K = solver.tangent(state).toarray()
    n = solver.n_free_u
    schur = K[:n, :n] - K[:n, n:] @ np.linalg.solve(K[n:, n:], K[n:, :n])
    assert np.allclose(omega, np.sort(np.linalg.eigvalsh(schur))[:3], rtol=1e-8, atol=1e-10)
    assert modes.shape == (solid.n_u, 3)


def test_energy_descent_leaves_an_unstable_equilibrium_for_a_stable_branch():
    # the homogeneous state at stretch 0.5 is an equilibrium but unstable on this mesh
    # (a negative Hessian eigenvalue: the block buckles); descent from a perturbed start
    # must find a lower-energy, stable equilibrium
    solver = uniaxial_solver(40.0, 0.5, NewtonOptions(max_iterations=200))
    solid = solver.solid
    homogeneous = _homogeneous_half_stretch(solid)
    omega, modes = solver.lowest_modes(homogeneous, k=1)
    assert omega[0] < 0
    start = State(1.0, homogeneous.u + 1e-3 * modes[:, 0] / np.abs(modes[:, 0]).max(), homogeneous.p)
    buckled = solver.equilibrate(start)
    assert solver.total_energy(buckled) < solver.total_energy(homogeneous) - 1e-4
    assert solver.lowest_modes(buckled, k=1)[0][0] > 0
    assert solver.unstable_directions(buckled) == 0 and solver.unstable_directions(homogeneous) == 1


def test_a_path_that_spends_its_iteration_budget_stops_at_its_last_equilibrium():
    # a creep (many short steps, each converging slowly) must end, with the state it reached
    free = uniaxial_solver(40.0, 0.7, NewtonOptions(dt_initial=0.25)).solve()
    before_last = sum(r.iterations for r in free.steps[:-1])      # all but the last step's
    assert len(free.steps) > 2 and free.steps[-1].iterations > 0
    solver = uniaxial_solver(40.0, 0.7, NewtonOptions(dt_initial=0.25, iteration_budget=before_last))
    with pytest.raises(SolverFailed, match="iteration_budget") as info:
        solver.solve()
    stop = info.value
    assert 0.0 < stop.t_reached < 1.0 and stop.last_state.t == stop.t_reached
    assert sum(r.iterations for r in stop.history) == before_last
    assert np.all(np.isfinite(stop.last_state.u))


def test_periodic_box_compression_is_the_uniaxial_state():
    # periodic in x with the jump u_x(L) = u_x(0) + (s - 1) L t, bottom on rollers, top free
    s, G, lam = 0.8, 2.0, 40.0
    body = rectangle(1.0, 1.0, 4, 4, periodic=True)
    solid = Solid(body, NeoHookean(G, lam))
    right, left = solid.periodic_node_pairs()
    c = Constraints(solid.n_u)
    c.tie(solid.node_dofs(right, 0), solid.node_dofs(left, 0), lambda t: t * (s - 1.0) * body.L)
    c.tie(solid.node_dofs(right, 1), solid.node_dofs(left, 1), 0.0)
    bottom = np.setdiff1d(solid.boundary_nodes("bottom"), right)   # tied slaves follow their masters
    c.fix(solid.node_dofs(bottom, 1), 0.0)
    c.fix(solid.node_dofs(solid.nodes_where(lambda x, y: (x == 0) & (y == 0)), 0), 0.0)
    sol = NewtonSolver(solid, c).solve()
    u = sol.state.u
    ref = uniaxial_plane_strain(G, lam, s)
    top = solid.boundary_nodes("top")
    assert np.allclose(1.0 + u[solid.node_dofs(top, 1)], ref["lateral_stretch"], rtol=1e-9)
    assert np.allclose(u[solid.node_dofs(right, 0)] - u[solid.node_dofs(left, 0)], (s - 1.0))


def test_dead_surface_load_balances_the_internal_force():
    solid = bilayer_solid("mixed")
    c = Constraints(solid.n_u).fix(solid.node_dofs(solid.boundary_nodes("bottom")), 0.0)
    f = solid.surface_load("top", lambda x, y: (0.0 * x, -0.5 * np.sin(np.pi * x)))
    assert f[1::2].sum() == pytest.approx(-0.5 * 2 / np.pi, rel=1e-6)
    sol = NewtonSolver(solid, c, terms=[LinearLoad(f)]).solve()
    f_int = NewtonSolver(solid, c).internal_force(sol.state)
    free = c.free_dofs
    assert np.allclose(f_int[free], f[free], atol=1e-9 * np.abs(f).max())


def test_on_unstable_perturb_continues_on_the_stable_branch():
    # compressing to stretch 0.5 converges, by symmetry, to the homogeneous state, which is
    # unstable on this mesh; with on_unstable="perturb" the solver leaves it for a stable one
    plain = uniaxial_solver(40.0, 0.5)
    s_plain = plain.solve().state
    assert plain.unstable_directions(s_plain) >= 1
    solver = uniaxial_solver(40.0, 0.5, NewtonOptions(on_unstable="perturb", max_iterations=200))
    sol = solver.solve()
    assert sum(s.branch_switches for s in sol.accepted_steps) >= 1
    assert solver.unstable_directions(sol.state) == 0
    assert solver.total_energy(sol.state) < plain.total_energy(s_plain)



def test_one_assembly_at_the_multiplier_estimate_gives_the_reduced_energy_and_gradient():
    """The energy is quadratic in p: E and dE/du at p*(u) follow exactly from the SQP assembly at
    any p_hat (`NewtonSolver._reduced_from_sqp`), as a direct assembly at p*(u) gives them."""
    rng = np.random.default_rng(7)
    solid = bilayer_solid("mixed")
    c = Constraints(solid.n_u)
    c.fix(solid.node_dofs(solid.boundary_nodes("bottom")), 0.0)
    solver = NewtonSolver(solid, c, terms=[QuarticSurfaceSpring(solid, k=3.0, c=1.3)])
    u = c.expand(0.01 * rng.standard_normal(solver.n_free_u), 1.0)
    state = State(1.0, u, solid.pressure_for(u))
    p_hat = state.p + 0.5 * rng.standard_normal(solid.n_p)
    E, R, _, R_sqp, _ = solver._reduced_from_sqp(state, p_hat)
    E_direct, R_direct, _, _ = solver._evaluate(state, order=1)
    n = solver.n_free_u
    assert E == pytest.approx(E_direct, rel=1e-12)
    assert np.allclose(R[:n], R_direct[:n], rtol=0, atol=1e-10 * np.abs(R_direct[:n]).max())
    assert not np.allclose(R_sqp[:n], R_direct[:n], atol=1e-3 * np.abs(R_direct[:n]).max())


def test_moved_dofs_are_followed_by_the_linear_response_of_the_last_tangent():
    """`NewtonSolver.follow_moves`: the moved dofs take their moves; the others follow as the
    minimiser of the last factorised tangent's quadratic model does (checked on a converged
    uniaxial state, where it is the linear elastic response)."""
    solver = uniaxial_solver(40.0, 0.9)
    state = solver.solve(1.0).state
    top = solver.solid.node_dofs(solver.solid.boundary_nodes("top"), 1)
    free_top = top[solver.constraints.dof_map[top] >= 0][:2]
    u, p = solver.follow_moves(state.u, state.p, free_top, [1e-4, -2e-4])
    assert np.allclose(u[free_top] - state.u[free_top], [1e-4, -2e-4], rtol=1e-9)
    # the quadratic model's gradient vanishes on every other unknown (the model of the last
    # factorisation, at the last-but-one iterate: the converged state's tangent to round-off)
    K = solver.tangent(state)
    d = np.concatenate([solver.constraints.restrict(u) - solver.constraints.restrict(state.u), p - state.p])
    r = K @ d
    m = np.ones(solver.n_unknowns, bool)
    m[solver.constraints.dof_map[free_top]] = False
    assert np.abs(r[m]).max() < 1e-4 * np.abs(r[~m]).max()
    others = np.setdiff1d(np.nonzero(solver.constraints.dof_map >= 0)[0], free_top)
    assert np.abs(u[others] - state.u[others]).max() > 1e-6       # the body did follow


def test_a_push_too_small_to_leave_a_saddle_is_followed_down_the_mode():
    """With a push along the lowest mode far too small for the descent to leave the saddle (it
    converges straight back), the solver goes down the mode until the energy stops falling
    (`NewtonSolver._down_the_mode`) and descends from there onto the stable branch."""
    solver = uniaxial_solver(40.0, 0.5, NewtonOptions(on_unstable="perturb", perturbation=1e-14,
                                                      max_iterations=200))
    homogeneous = _homogeneous_half_stretch(solver.solid)
    E0 = solver.total_energy(homogeneous)
    mode = solver.lowest_modes(homogeneous, k=1)[1][:, 0]
    lowest = solver._down_the_mode(homogeneous, mode / np.abs(mode).max(), E0, 1e-3)
    assert lowest is not None and solver.total_energy(lowest) < E0 - 1e-4
    rec = StepRecord(1.0, 1.0, False)
    buckled = solver.equilibrate(homogeneous, record=rec)
    assert rec.branch_switches >= 1
    assert solver.unstable_directions(buckled) == 0
    assert solver.total_energy(buckled) < E0 - 1e-4


def test_a_descent_that_lands_on_a_saddle_again_follows_the_mode_down():
    """The first departure from a saddle is the small push; where its descent lands on a saddle
    again (here: the push's descent is made to stop at once, on the pushed, still unstable
    state), the next departure follows the mode down (`NewtonSolver._down_the_mode`) instead
    of pushing again, and ends on the stable branch."""
    solver = uniaxial_solver(40.0, 0.5, NewtonOptions(on_unstable="perturb", max_iterations=200))
    homogeneous = _homogeneous_half_stretch(solver.solid)
    E0 = solver.total_energy(homogeneous)
    newton, down = solver._newton, solver._down_the_mode
    calls = []

    def stop_once(start, rec, **kw):
        calls.append("newton")
        return start if calls.count("newton") == 2 else newton(start, rec, **kw)

    def spy(*args, **kw):
        calls.append("down")
        return down(*args, **kw)

    solver._newton, solver._down_the_mode = stop_once, spy
    rec = StepRecord(1.0, 1.0, False)
    buckled = solver.equilibrate(homogeneous, record=rec)
    # equilibrate's own Newton, the push's (stopped), then down the mode and its descent
    assert calls[:4] == ["newton", "newton", "down", "newton"]
    assert rec.branch_switches >= 2
    assert solver.unstable_directions(buckled) == 0
    assert solver.total_energy(buckled) < E0 - 1e-4


def test_the_levenberg_marquardt_shift_follows_the_trust_region_rule():
    """A full step lowers the shift a level (none below the first), a step of at least a quarter
    keeps it, a shorter one raises it a level; an unshifted iteration stays unshifted."""
    from fem.newton import next_shift

    o = NewtonOptions(shift_initial=1e-4, shift_factor=10.0)
    assert next_shift(1e-2, 1.0, o) == pytest.approx(1e-3)
    assert next_shift(1e-4, 1.0, o) == 0.0
    assert next_shift(1e-2, 0.5, o) == 1e-2
    assert next_shift(1e-2, 0.25, o) == 1e-2
    assert next_shift(1e-2, 0.1, o) == pytest.approx(1e-1)
    assert next_shift(0.0, 0.01, o) == 0.0


def test_the_chord_rule_reuses_a_factorisation_deep_in_the_quadratic_basin():
    """With the chord rule a solve reaches the same equilibrium (the uniaxial closed form) and
    stability verdict with fewer factorisations: steps after a hundredfold contraction reuse the
    last one; without it every iteration factorises."""
    runs = {}
    for contraction in (0.0, 0.01):
        solver = uniaxial_solver(400.0, 0.7, NewtonOptions(chord_contraction=contraction, rtol=1e-12), n=6)
        sol = solver.solve()
        f = solver.internal_force(sol.state)
        stress = f[solver.solid.node_dofs(solver.solid.boundary_nodes("right"), 0)].sum()
        assert stress == pytest.approx(uniaxial_plane_strain(2.0, 400.0, 0.7)["nominal_stress"], rel=1e-9)
        assert all(s.unstable_directions == 0 for s in sol.accepted_steps[1:])
        runs[contraction] = (solver.counts["factorization"], solver.counts["chord"])
    (plain, no_chords), (chorded, chords) = runs[0.0], runs[0.01]
    assert no_chords == 0 and chords >= 1
    assert chorded <= plain - chords + 2          # each chord step a factorisation saved, give or take
    assert chorded < plain


def test_a_descent_with_convex_models_leaves_a_saddle_instead_of_converging_onto_it():
    """Off the homogeneous state at stretch 0.5 (a saddle: one negative eigenvalue) mostly along
    a stable mode, the Newton step is a descent direction that goes to the saddle, and Newton
    with indefinite models converges onto it; with convex models only (every tangent with a
    negative direction shifted) the iteration goes down the negative mode to a stable state."""
    runs = {}
    for convex in (False, True):
        solver = uniaxial_solver(40.0, 0.5, NewtonOptions(max_iterations=200, convex_models=convex))
        homogeneous = _homogeneous_half_stretch(solver.solid)
        unstable, stable = (m / np.abs(m).max() for m in solver.lowest_modes(homogeneous, k=2)[1].T)
        start = State(1.0, homogeneous.u + 1e-6 * unstable + 1e-2 * stable, homogeneous.p)
        state = solver.equilibrate(start)
        runs[convex] = (solver.unstable_directions(state), solver.total_energy(state) - solver.total_energy(homogeneous))
    (saddle, dE_saddle), (stable, dE_stable) = runs[False], runs[True]
    assert saddle == 1 and abs(dE_saddle) < 1e-12
    assert stable == 0 and dE_stable < -0.1


@pytest.mark.parametrize("below, counted", [(0.1, 0), (10.0, 1)])
def test_a_negative_eigenvalue_within_round_off_of_zero_is_not_counted(below, counted):
    """The homogeneous stretch-0.5 state's tangent, shifted on the displacements so that the
    Schur complement's lowest eigenvalue is -below x NEUTRAL x (mean |diagonal| of K_uu): a
    tenth of the bound is a neutral mode and not counted, ten times the bound is."""
    from fem.newton import NEUTRAL

    solver = uniaxial_solver(40.0, 0.5)
    state = _homogeneous_half_stretch(solver.solid)
    K = solver.tangent(state).tocsc()
    n = solver.n_free_u
    B = sp.diags(np.r_[np.ones(n), np.zeros(K.shape[0] - n)])
    omega0 = solver.lowest_modes(state, k=1)[0][0]
    assert omega0 < 0
    scale = (np.abs(K.diagonal()[:n]).mean() - omega0) / (1.0 + below * NEUTRAL)
    shifted = (K - (omega0 + below * NEUTRAL * scale) * B).tocsc()
    assert np.abs(shifted.diagonal()[:n]).mean() == pytest.approx(scale, rel=1e-12)
    dense = shifted.toarray()
    schur = dense[:n, :n] - dense[:n, n:] @ np.linalg.solve(dense[n:, n:], dense[n:, :n])
    lowest = np.linalg.eigvalsh(schur)[:2]
    assert lowest[0] == pytest.approx(-below * NEUTRAL * scale, rel=1e-3) and lowest[1] > 0
    assert solver._negative_count(shifted) - solver.solid.n_p == 1
    assert solver.unstable_directions(state, K=shifted) == counted
