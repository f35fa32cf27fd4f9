"""The path driver (`fem_vs_lattice.paths`) on a problem whose folds are known in closed form.

Two degrees of freedom under a displacement load d:

    E(x; d) = k/2 (x1 - d)^2 + a (x1^4/4 - x1^2/2) + c/2 (x2 - x1/2)^2,

a spring pulling a bistable element (a > k), with a stiff follower x2. Equilibria satisfy
d = x1 + (a/k)(x1^3 - x1); the branch x1 < 0 ends at the fold x1 = -sqrt((1 - k/a)/3), where
d* = 2 (a/k) |x1|^3 ... (computed below), and the state snaps to x1 > 0. By symmetry the branch
x1 > 0 ends at -d* on the way back: hysteresis between +-d*.
"""
import json
import math
import pickle

import numpy as np
import pytest

from fem_vs_lattice.paths import Equilibrium, NotConverged, PathControls, Phase, follow_path
from fem_vs_lattice.paths.equilibrium import extrapolation_weights

K, A, C = 1.0, 2.0, 50.0
X_FOLD = math.sqrt((1 - K / A) / 3)
D_FOLD = -X_FOLD + (A / K) * (X_FOLD - X_FOLD**3)        # d at x1 = -X_FOLD, by symmetry +d*


class _ToySolver:
    """What the toy solvers below share of the PathSolver interface: the driver's extrapolation
    as the predictor, and the count of gradient evaluations."""

    def __init__(self):
        self.evaluations = 0

    def predict(self, load, branch):
        w = extrapolation_weights([e.load for e in branch], load)
        return sum(wi * e.state for wi, e in zip(w, branch))

    def counts(self):
        return {"evaluations": self.evaluations}


class SnapSpring(_ToySolver):
    """A dense Newton solver of the two-degree-of-freedom model, with the PathSolver interface."""

    @staticmethod
    def energy(x, d):
        return 0.5 * K * (x[0] - d)**2 + A * (x[0]**4 / 4 - x[0]**2 / 2) + 0.5 * C * (x[1] - x[0] / 2)**2

    def gradient_hessian(self, x, d):
        self.evaluations += 1
        g = np.array([K * (x[0] - d) + A * (x[0]**3 - x[0]) - 0.5 * C * (x[1] - x[0] / 2),
                      C * (x[1] - x[0] / 2)])
        H = np.array([[K + A * (3 * x[0]**2 - 1) + C / 4, -C / 2], [-C / 2, C]])
        return g, H

    def _equilibrium(self, x, d, iterations):
        _, H = self.gradient_hessian(x, d)
        return Equilibrium(load=d, state=x, energy=self.energy(x, d), force=-K * (x[0] - d),
                           unstable_directions=int(np.sum(np.linalg.eigvalsh(H) < 0)),
                           iterations=iterations, measures={"x1": float(x[0])})

    def equilibrate(self, load, guess, *, descent=False):
        x = np.array(guess, dtype=float)
        for it in range(200 if descent else 8):
            g, H = self.gradient_hessian(x, load)
            if np.linalg.norm(g) < 1e-12:
                return self._equilibrium(x, load, it)
            w, V = np.linalg.eigh(H)
            if descent:              # |eigenvalues|, floored: a descent direction (saddle-free Newton)
                w = np.maximum(np.abs(w), 1e-2 * np.abs(w).max())
            step = -V @ ((V.T @ g) / w)
            if descent:
                while self.energy(x + step, load) > self.energy(x, load):
                    step *= 0.5
            x = x + step
        raise NotConverged(f"no equilibrium at d = {load}")


def test_the_fold_closed_form():
    # the fold is where dd/dx1 = 0 on the branch x1 < 0, and d* > 0
    assert 1 + (A / K) * (3 * X_FOLD**2 - 1) == pytest.approx(0, abs=1e-12)
    assert D_FOLD == pytest.approx(2 / (3 * math.sqrt(6)), rel=1e-12)


@pytest.mark.parametrize("tolerance", [0.02, 0.001])
def test_folds_located_to_the_tolerance_and_the_jump_lands_on_the_other_branch(tolerance):
    solver = SnapSpring()
    start = solver.equilibrate(-1.0, np.array([-1.2, -0.6]), descent=True)
    controls = PathControls(initial=0.1, tolerance=tolerance, max=0.2, max_force_change=0.2)
    path = follow_path(solver, start, (Phase("forward", 1.0, 1.0), Phase("back", -1.0, -1.0)), controls)
    assert path.complete
    forward, back = [j for j in path.jumps if j["phase"] == "forward"], [j for j in path.jumps if j["phase"] == "back"]
    assert len(forward) == 1 and len(back) == 1
    # the last stable state before the snap is within the tolerance below the fold, the first after it beyond
    assert D_FOLD - tolerance * 1.0001 <= forward[0]["load_before"] <= D_FOLD < forward[0]["load"]
    assert forward[0]["load"] - forward[0]["load_before"] <= tolerance * 1.0001
    assert -D_FOLD + tolerance * 1.0001 >= back[0]["load_before"] >= -D_FOLD > back[0]["load"]
    # every accepted point is a stable equilibrium on the branch the hysteresis says
    for p in path.points:
        assert p.equilibrium.unstable_directions == 0
        x1, d = p.equilibrium.measures["x1"], p.load
        assert d == pytest.approx(x1 + (A / K) * (x1**3 - x1), abs=1e-10)
    after = path.points[forward[0]["index"]].equilibrium.measures["x1"]
    assert after > X_FOLD                              # snapped to the other well
    # the force jumps by the closed-form amount at the fold (within the tolerance's change)
    x_after = np.roots([A / K, 0, 1 - A / K, -forward[0]["load"]]).real.max()
    assert forward[0]["force_after"] == pytest.approx(-K * (x_after - forward[0]["load"]), abs=1e-9)


def test_the_path_s_cost_is_split_by_kind_of_solver_call_and_adds_up():
    solver = SnapSpring()
    start = solver.equilibrate(-1.0, np.array([-1.2, -0.6]), descent=True)
    before = solver.evaluations
    controls = PathControls(initial=0.1, tolerance=0.02, max=0.2, max_force_change=0.2)
    path = follow_path(solver, start, (Phase("forward", 1.0, 1.0), Phase("back", -1.0, -1.0)), controls)
    cost, counts = path.counts["cost"], path.counts
    assert sum(c["evaluations"] for c in cost.values()) == solver.evaluations - before
    assert cost["descent"]["calls"] == counts["descents"] == 2        # one snap each way
    assert cost["accepted"]["calls"] + cost["rejected"]["calls"] == counts["correctors"]
    assert cost["rejected"]["calls"] == sum(counts[f"rejected_{r}"] for r in
                                            ("not_converged", "unstable", "signature", "force_change")) + 2
    # every point after the start came from an accepted corrector or a descent (no refinement here)
    assert cost["accepted"]["calls"] + cost["descent"]["calls"] + cost["refinement"]["calls"] == len(path.points) - 1


def test_a_smooth_branch_has_no_jump_and_steps_grow():
    solver = SnapSpring()
    start = solver.equilibrate(0.5, np.array([1.2, 0.6]), descent=True)
    path = follow_path(solver, start, (Phase("forward", 1.0, 3.0),),
                       PathControls(initial=0.01, tolerance=0.01, max=1.0))
    assert path.jumps == [] and path.complete
    steps = [p.step for p in path.points[1:]]
    assert max(steps) > 10 * steps[0]
    assert path.counts["descents"] == 0


class StickSlip(_ToySolver):
    """The Prandtl-Tomlinson model: a particle x dragged by a spring from d over a periodic
    potential, E(x; d) = (x - d)^2 / 2 - eta / (4 pi^2) cos(2 pi x), with eta > 1. Its stable
    branches end where 1 + eta cos(2 pi x) = 0, at the loads D_STICK + n: a sawtooth of folds
    exactly one period apart, as the lattice's contact edge snapping site by site."""

    eta = 3.0

    def energy(self, x, d):
        return 0.5 * (x - d) ** 2 - self.eta / (4 * math.pi**2) * math.cos(2 * math.pi * x)

    def gradient_hessian(self, x, d):
        self.evaluations += 1
        return (x - d + self.eta / (2 * math.pi) * math.sin(2 * math.pi * x),
                1 + self.eta * math.cos(2 * math.pi * x))

    def equilibrate(self, load, guess, *, descent=False):
        x = float(guess)
        for it in range(200 if descent else 8):
            g, H = self.gradient_hessian(x, load)
            if abs(g) < 1e-12 and H > 0:
                return Equilibrium(load=load, state=x, energy=self.energy(x, load), force=load - x,
                                   unstable_directions=0, iterations=it, measures={})
            if H <= 0 and not descent:
                raise NotConverged(f"negative curvature at d = {load}")
            # a descent leaves the inflection of a fold by steps of 0.05 downhill, then Newton
            x += -g / H if H > 1.0 or not descent else -math.copysign(0.05, g)
        raise NotConverged(f"no equilibrium at d = {load}")

    @classmethod
    def fold(cls):
        """The load at the end of the stable branch of the well around x = 0."""
        theta = math.acos(-1.0 / cls.eta)
        return theta / (2 * math.pi) + cls.eta / (2 * math.pi) * math.sin(theta)


def test_a_sawtooth_s_periodic_ends_are_aimed_at_located_alike_and_cost_fewer_correctors():
    tol = 0.01
    runs = {}
    for aim in (False, True):
        solver = StickSlip()
        start = solver.equilibrate(0.0, 0.0, descent=True)
        controls = PathControls(initial=0.25, tolerance=tol, max=0.5, max_force_change=0.5, max_force_deviation=0.1,
                                jump_force=0.1, periodic_ends=aim)
        runs[aim] = follow_path(solver, start, (Phase("forward", 1.0, 8.0),), controls)
    folds = [StickSlip.fold() + n for n in range(8) if StickSlip.fold() + n < 8.0]
    for path in runs.values():
        assert path.complete and len(path.jumps) == len(folds) == 8
        # every tooth's end located to the tolerance, the first state after it in the next well
        for jump, fold in zip(path.jumps, folds):
            assert fold - tol * 1.0001 <= jump["load_before"] <= fold < jump["load"] <= jump["load_before"] + tol * 1.0001
            assert jump["force_after"] < jump["force_before"] - 0.5        # x slipped into the next well
        for p in path.points:
            g, H = StickSlip().gradient_hessian(p.load - p.force, p.load)   # x = d - force
            assert abs(g) < 1e-10 and H > 0
    plain, aimed = (runs[a].counts for a in (False, True))
    # from the third tooth on, each end costs an aimed step and one or two probes, not a bisection
    assert aimed["correctors"] < 0.7 * plain["correctors"]
    assert aimed["rejected_not_converged"] < 0.5 * plain["rejected_not_converged"]


def test_checkpoint_resumes_to_the_same_path(tmp_path, capfd):
    solver = SnapSpring()
    start = solver.equilibrate(-1.0, np.array([-1.2, -0.6]), descent=True)
    phases = (Phase("forward", 1.0, 1.0), Phase("back", -1.0, -1.0))
    controls = PathControls(initial=0.1, tolerance=0.01, max=0.2)
    whole = follow_path(solver, start, phases, controls)
    file = tmp_path / "path.checkpoint"
    # a checkpoint after the first phase, then a resumed run completes the second only
    first = follow_path(solver, start, phases[:1], controls, checkpoint=file, key="k")
    assert not file.exists() and first.complete

    class Stop(Exception):
        pass

    def stop_in_second_phase(point):
        if point.phase == "back":
            raise Stop

    with pytest.raises(Stop):
        follow_path(solver, start, phases, controls, checkpoint=file, key="k", progress=stop_in_second_phase)
    assert file.exists()
    capfd.readouterr()
    resumed = follow_path(solver, start, phases, controls, checkpoint=file, key="k")
    assert f"checkpoint {file}: resumed at forward 1 (" in capfd.readouterr().err
    assert [p.load for p in resumed.points] == pytest.approx([p.load for p in whole.points])
    assert [p.force for p in resumed.points] == [p.force for p in whole.points]
    assert [(r["phase"], r["load"]) for r in resumed.resumed] == [("forward", 1.0)] and whole.resumed == []
    with pytest.raises(ValueError, match="another path"):
        follow_path(solver, start, phases, controls, checkpoint=_saved(file, solver, start, phases, controls), key="other")


class _Marker:
    """Unpickling this creates the file ``path``."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.mark.parametrize("damage", ["truncated", "garbage", "pickle", "foreign type", "other format"])
def test_an_unreadable_checkpoint_is_named_and_the_path_starts_afresh(tmp_path, capfd, damage):
    """Cut short, garbage, a pickle (never loaded: it would leave a marker file), a dataclass the
    driver does not build, a layout of another version: one line on stderr, then the whole path
    from the start, the same as without a checkpoint."""
    from fem.files import write_npz

    solver = SnapSpring()
    start = solver.equilibrate(-1.0, np.array([-1.2, -0.6]), descent=True)
    phases = (Phase("forward", 1.0, 1.0), Phase("back", -1.0, -1.0))
    controls = PathControls(initial=0.1, tolerance=0.01, max=0.2)
    whole = follow_path(solver, start, phases, controls)
    file = _saved(tmp_path / "path.checkpoint", solver, start, phases, controls)
    data = file.read_bytes()
    if damage == "truncated":
        file.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        file.write_bytes(b"\x00" * 100)
    elif damage == "pickle":
        file.write_bytes(pickle.dumps(_Marker(str(tmp_path / "unpickled"))))
    else:
        tree = {"object": "os.system", "fields": {}} if damage == "foreign type" else None
        write_npz(file, tree=json.dumps({"format": 1 if damage == "foreign type" else 99, "tree": tree}))
    capfd.readouterr()
    again = follow_path(solver, start, phases, controls, checkpoint=file, key="k")
    err = capfd.readouterr().err
    assert err.startswith(f"checkpoint {file} unreadable (") and err.endswith("): starting the path afresh\n")
    assert again.resumed == [] and not file.exists() and not (tmp_path / "unpickled").exists()
    assert [p.load for p in again.points] == [p.load for p in whole.points]
    assert [p.force for p in again.points] == [p.force for p in whole.points]


def _saved(file, solver, start, phases, controls):
    """A checkpoint left at the end of the first phase."""

    def stop(point):
        if point.phase == "back":
            raise KeyboardInterrupt

    try:
        follow_path(solver, start, phases, controls, checkpoint=file, key="k", progress=stop)
    except KeyboardInterrupt:
        pass
    return file


class HystereticContact:
    """An indenter on a two-branch contact, with the hysteresis of adhesion (a stand-in for a
    solver): out of contact P = -0.1 d (weak attraction), in contact P = 10 (d - 2) + 0.1.
    The contact branch exists for d >= 0.5, the free one for d < 1.5, so P jumps by -4.75 on
    approach and by +14.85 on retraction. The state is the number of wrinkles attached."""

    attached_max = 1

    def force(self, d, n):
        return 10.0 * (d - 2.0) + 0.1 if n else -0.1 * d

    def energy_of_contact(self, d, n):
        return -10.0 if n else -0.05 * d

    def branch_exists(self, d, n):
        return d >= 0.5 if n else d < 1.5

    def landing(self, d, n):
        """The branch a descent from branch n at depth d lands on."""
        return 0 if n else self.attached_max

    def equilibrate(self, load, guess, *, descent=False):
        n = guess
        if not self.branch_exists(load, n):
            if not descent:
                raise NotConverged("the branch has ended")
            n = self.landing(load, n)
        return Equilibrium(load=load, state=n, energy=0.0, force=self.force(load, n), unstable_directions=0,
                           iterations=2, measures={"adhesion_energy": self.energy_of_contact(load, n)})

    def predict(self, load, branch):
        return branch[-1].state

    def counts(self):
        return {}


class TwoWrinkles(HystereticContact):
    """Two wrinkles: both snap on at d >= 1.5; on retraction one lets go below d = 1, the other
    below d = 0.3. With one attached P = 20 (d - 1): just after the first release the force is
    near zero though a wrinkle still adheres (energy -5 of the -10 of two), and it turns more
    tensile (-14 at d = 0.3) than with both (-9.9 at d = 1)."""

    attached_max = 2

    def force(self, d, n):
        return {2: 10.0 * (d - 2.0) + 0.1, 1: 20.0 * (d - 1.0), 0: -0.1 * d}[n]

    def energy_of_contact(self, d, n):
        return {2: -10.0, 1: -5.0, 0: -0.05 * d}[n]

    def branch_exists(self, d, n):
        return {2: d >= 1.0, 1: d >= 0.3, 0: d < 1.5}[n]

    def landing(self, d, n):
        return {2: 1 if d >= 0.3 else 0, 1: 0, 0: 2}[n]


def test_depth_path_marks_pull_in_and_pull_off_jumps_to_the_tolerance():
    from fem_vs_lattice.paths import depth_phases

    tol = 0.01
    controls = PathControls(initial=0.25, tolerance=tol, max=0.5, max_force_change=2.0)
    solver = HystereticContact()
    path = follow_path(solver, solver.equilibrate(0.0, 0), depth_phases(3.0), controls)
    pull_in, pull_off = path.jumps
    assert pull_in["phase"] == "approach" and pull_off["phase"] == "retraction"
    assert pull_in["descent"] and pull_off["descent"]
    # each branch end located to within the tolerance
    assert pull_in["load_before"] < 1.5 <= pull_in["load"] <= pull_in["load_before"] + tol * 1.0001
    assert pull_in["force_after"] - pull_in["force_before"] == pytest.approx(-4.75, abs=0.15)
    assert pull_off["load"] < 0.5 <= pull_off["load_before"] <= pull_off["load"] + tol * 1.0001
    assert pull_off["force_after"] - pull_off["force_before"] == pytest.approx(14.85, abs=0.15)
    # the path turns at the deepest point and stops once pulled off
    loads = [p.load for p in path.points]
    assert max(loads) == pytest.approx(3.0) and loads[-1] == pull_off["load"]
    assert path.counts["rejected_not_converged"] > 0
    assert min(p.force for p in path.points) == pytest.approx(10.0 * (0.5 - 2.0) + 0.1, abs=10 * tol)


def test_depth_path_goes_on_while_a_wrinkle_still_adheres_after_the_force_passes_zero():
    # a force-only detachment test stops right after the first release (|P| = 0.2 < 5 % of 9.9)
    # and gives pull-off 9.9; the adhesion energy (still half its largest) keeps the path going
    from fem_vs_lattice.paths import depth_phases

    tol = 0.01
    solver = TwoWrinkles()
    path = follow_path(solver, solver.equilibrate(0.0, 0), depth_phases(3.0),
                       PathControls(initial=0.25, tolerance=tol, max=0.5, max_force_change=2.0))
    releases = [j for j in path.jumps if j["phase"] == "retraction"]
    assert len(releases) == 2
    assert releases[0]["load"] < 1.0 <= releases[0]["load_before"]
    assert releases[1]["load"] < 0.3 <= releases[1]["load_before"]
    assert path.points[-1].load == releases[1]["load"]
    assert -min(p.force for p in path.points) == pytest.approx(14.0, abs=20 * tol)


def test_a_coarse_path_still_locates_the_pull_off_s_snap_to_the_pull_off_tolerance():
    # steps of 0.1 through the path; the two releases on retraction, each ending the most tensile
    # stretch so far, are located to 0.01 as on a path of 0.01 throughout, the pull-in only to 0.1
    from fem_vs_lattice.paths import depth_phases

    fine, coarse = 0.01, 0.1
    paths = {}
    for name, controls in (("fine", PathControls(initial=0.25, tolerance=fine, max=0.5, max_force_change=2.0)),
                           ("coarse", PathControls(initial=0.25, tolerance=coarse, max=0.5, max_force_change=2.0,
                                                   pull_off_tolerance=fine))):
        solver = TwoWrinkles()
        paths[name] = follow_path(solver, solver.equilibrate(0.0, 0), depth_phases(3.0), controls)
    for path in paths.values():
        pull_in, first, last = path.jumps
        assert pull_in["phase"] == "approach" and first["phase"] == last["phase"] == "retraction"
        assert first["load"] < 1.0 <= first["load_before"] <= first["load"] + fine * 1.0001
        assert last["load"] < 0.3 <= last["load_before"] <= last["load"] + fine * 1.0001
        assert -min(p.force for p in path.points) == pytest.approx(14.0, abs=20 * fine)
    pull_in = paths["coarse"].jumps[0]
    assert pull_in["load_before"] < 1.5 <= pull_in["load"] <= pull_in["load_before"] + coarse * 1.0001
    assert paths["coarse"].counts["correctors"] < paths["fine"].counts["correctors"]
    with pytest.raises(ValueError, match="pull_off_tolerance"):
        PathControls(pull_off_tolerance=0.0).check()


def _symmetric_matrices(n=40, count=6):
    """A sparse symmetric matrix shifted between consecutive eigenvalues: k = 0 .. count - 1
    negative eigenvalues (checked densely)."""
    import scipy.sparse as sp

    rng = np.random.default_rng(3)
    A = sp.random(n, n, density=0.08, random_state=rng)
    A = (A + A.T + sp.diags(np.linspace(1.0, 4.0, n))).tocsc()
    w = np.sort(np.linalg.eigvalsh(A.toarray()))
    for k in range(count):
        M = (A - (w[0] - 1.0 if k == 0 else 0.5 * (w[k - 1] + w[k])) * sp.identity(n)).tocsc()
        assert int(np.sum(np.linalg.eigvalsh(M.toarray()) < 0)) == k
        yield M, k


def test_the_fem_s_inertia_count_is_that_of_dense_eigenvalues():
    from fem.linalg import symmetric_lu

    counts = []
    for M, negative in _symmetric_matrices():
        lu, n = symmetric_lu(M)
        if n() is not None:
            assert n() == negative
            counts.append(n())
        assert np.allclose(M @ lu.solve(np.ones(M.shape[0])), 1.0, atol=1e-8)
    assert len(set(counts)) >= 3


def test_the_lattice_newtons_inertia_count_is_that_of_dense_eigenvalues():
    from lattice.linalg import symmetric_lu

    counts = []
    for M, negative in _symmetric_matrices():
        for natural in (False, True):
            lu, n = symmetric_lu(M, natural)
            if n is not None:                    # diagonal pivots held: the count is exact
                assert n == negative
                counts.append(n)
            assert np.allclose(M @ lu.solve(np.ones(M.shape[0])), 1.0, atol=1e-8)
    assert len(set(counts)) >= 3                # several inertias were checked


def test_the_fem_newtons_inertia_count_is_that_of_dense_eigenvalues():
    """The FEM solver's factorisation (its cached ordering, the natural order for SuperLU)
    counts the negative pivots of the saddle-point tangent minus the pressure unknowns; on a
    displacement-only body with no pressure that is the count itself."""
    from fem import Constraints, NeoHookean, NewtonSolver, Solid, rectangle

    body = rectangle(2.0, 2.0, 2, 2)
    solid = Solid(body, NeoHookean(1.0, 10.0), formulation="displacement", degree=1)
    counts = []
    for M, negative in _symmetric_matrices(n=solid.n_u):
        solver = NewtonSolver(solid, Constraints(solid.n_u))
        lu, inertia = solver._factorize(M)
        if inertia() is not None:
            assert inertia() == negative
            counts.append(negative)
        assert np.allclose(M @ lu.solve(np.ones(M.shape[0])), 1.0, atol=1e-8)
    assert len(set(counts)) >= 3


def test_the_predictor_keeps_points_entering_contact_out_of_the_wall():
    """`keep_out_of_wall`: a point the extrapolation puts inside the wall gap, having been outside
    it, is moved along the normal onto it; a point already in compressive contact is kept."""
    from fem_vs_lattice.paths.equilibrium import keep_out_of_wall
    points = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]])
    normal = np.array([[0.0, -1.0], [0.6, -0.8], [0.0, -1.0]])
    gap = np.array([1.2, 1.0, 1.4])
    last_gap = np.array([1.55, 1.6, 1.3])
    moved, mask = keep_out_of_wall(points, gap, normal, last_gap, wall_gap=1.5)
    assert mask.sum() == 2
    assert np.allclose(moved[0], [0.0, 1.0 - 0.3])
    assert np.allclose(moved[1], [1.0 + 0.6 * 0.5, 1.0 - 0.8 * 0.5])
    assert np.allclose(moved[2], points[2])          # it was already inside the wall gap


def _dropped_arc_check(points, *, R=50.0, arc_top=12.0, rc=6.0, period=None):
    """The lattice path's dropped-arc check on a solid of the given points, indenter centre
    (0, R) at load 0 (lowest point at the origin)."""
    from types import SimpleNamespace

    from fem_vs_lattice.paths.lattice_indentation import LatticeIndentation

    points = np.asarray(points, dtype=float)
    session = SimpleNamespace(R=R, arc_top=arc_top, rc=rc, period=period,
                              solid=np.arange(len(points)),
                              center=lambda load: np.array([0.0, R - load]))
    probe = LatticeIndentation.__new__(LatticeIndentation)
    probe.session = session
    return probe._clear_of_dropped_arc(points, 0.0)


def test_the_dropped_arc_check_measures_the_distance_to_the_part_not_built():
    R, arc_top, rc = 50.0, 12.0, 6.0
    first = math.acos(1.0 - arc_top / R) + 1.0 / R   # the first dropped particle's angle
    beyond = first + 0.1
    on_dropped = np.array([R * math.sin(beyond), R - R * math.cos(beyond)])
    outward = (on_dropped - [0.0, R]) / R   # the circle's outward normal there
    # under the kept arc's lowest point, and well above H: far from the dropped part
    assert _dropped_arc_check([[0.0, -1.0], [0.0, 2.0 * rc]])
    # just outside the circle beyond the kept arc: within rc of it, and just out of reach
    assert not _dropped_arc_check([on_dropped + (rc - 0.5) * outward])
    assert _dropped_arc_check([on_dropped + (rc + 0.5) * outward])
    # near the kept arc's end (inside the circle): the distance is to the first dropped point
    end = np.array([R * math.sin(first), R - R * math.cos(first)])
    assert not _dropped_arc_check([end + [0.0, -(rc - 0.5)]])
    # a periodic image: the same point one period away is as near
    assert not _dropped_arc_check([on_dropped + (rc - 0.5) * outward + [300.0, 0.0]], period=300.0)


def test_a_lattice_path_interrupted_in_its_retraction_resumes_to_the_same_path(tmp_path, capfd):
    """The lattice's state (all positions) goes through the checkpoint: a run stopped in the
    retraction and started again resumes there and ends on the uninterrupted path, point for
    point, to the force tolerance's reach."""
    from fem_vs_lattice.paths.indentation import lattice_indentation

    block = dict(G=1.0, lam=50.0, R=6.0, eps=0.5, sigma=1.5, rc=6.0, L=30, H=12)
    options = dict(initial_gap=3.0, max_depth=1.5, force_tolerance=1e-6, keep_surfaces=False)
    whole = lattice_indentation(**block, **options)
    file = tmp_path / "jkr.checkpoint"

    class Stop(Exception):
        pass

    def stop_in_retraction(point):
        if point.phase == "retraction" and point.load < 1.2:
            raise Stop

    with pytest.raises(Stop):
        lattice_indentation(**block, **options, progress=stop_in_retraction, checkpoint=file,
                            checkpoint_every=0.0)
    assert file.exists()
    capfd.readouterr()
    resumed = lattice_indentation(**block, **options, checkpoint=file)
    assert f"checkpoint {file}: resumed at retraction" in capfd.readouterr().err
    assert not file.exists()
    a, b = whole["curve"], resumed["curve"]
    assert a["phase"] == b["phase"] and a["depth"] == pytest.approx(b["depth"], abs=1e-12)
    assert np.allclose(a["force"], b["force"], rtol=0, atol=1e-5)


class SkewedWell:
    """A solver whose equilibrium at load d has the force F(d) = (d - 0.3)^2 + (d - 0.3)^3 - 1,
    most tensile at d = 0.3 (F = -1), skewed so that one parabola through coarse points misses."""

    def __init__(self):
        self.evaluations = 0

    def equilibrate(self, load, guess, *, descent=False):
        self.evaluations += 1
        s = load - 0.3
        return Equilibrium(load=load, state=np.array([load]), energy=0.0, force=s**2 + s**3 - 1.0,
                           unstable_directions=0, iterations=1)

    def predict(self, load, branch):
        return np.array([load])

    def counts(self):
        return {"evaluations": self.evaluations}


def test_the_pull_off_minimum_is_located_by_successive_parabolas_to_the_tolerance():
    solver = SkewedWell()
    controls = PathControls(initial=0.3, tolerance=0.01, max=0.3, max_force_change=10.0)
    path = follow_path(solver, solver.equilibrate(1.0, None), (Phase("retraction", -1.0, -0.5, refine_minimum=True),),
                       controls)
    refined = [p for p in path.points if p.refined]
    assert len(refined) >= 2                       # one parabola through points 0.3 apart is not enough
    best = min(path.points, key=lambda p: p.force)
    assert best.force == pytest.approx(-1.0, abs=1e-4)
    assert abs(best.load - 0.3) < controls.tolerance
    loads = [p.load for p in path.points]
    assert loads == sorted(loads, reverse=True)    # inserted in load order


def test_the_lattice_ordering_is_the_one_with_fewer_entries_in_the_factors():
    """`lattice_ordering` returns the nested dissection where its factors are smaller than
    SuperLU's minimum degree's, else None (minimum degree): checked against both factorisations
    on a uniform block and on a graded periodic bilayer."""
    import scipy.sparse as sp

    from fem.ordering import nested_dissection
    from fem_vs_lattice.paths.lattice_indentation import lattice_ordering
    from lattice.builders import Grading, Material, block, graded_bilayer
    from lattice.hessian import stiffness_matrix
    from lattice.linalg import symmetric_lu
    from lattice.ties import Reduction, hanging_dofs

    chosen = []
    for lattice, box in ((block(60, 30, Material(2.0, 40.0)), None),
                         (graded_bilayer(128, 64, 2, Material(2.0, 40.0), Material(200.0, 4000.0), Grading(8, 4, 2)),
                          128.0)):
        bottom = np.flatnonzero(lattice.positions[:, 1] == lattice.positions[:, 1].min())
        free = np.setdiff1d(np.arange(2 * lattice.n_atoms), np.union1d(2 * bottom + 1, hanging_dofs(lattice)))
        K = Reduction(lattice, free).matrix(stiffness_matrix(lattice, lattice.positions, box))
        K = (K + 1e-8 * np.abs(K.diagonal()).mean() * sp.identity(K.shape[0], format="csc")).tocsc()
        perm = nested_dissection(K, lattice.positions[free // 2])
        entries = {"dissection": symmetric_lu(K[perm][:, perm].tocsc(), natural=True)[0].nnz,
                   "minimum degree": symmetric_lu(K)[0].nnz}
        out = lattice_ordering(lattice, free, box)
        chosen.append("minimum degree" if out is None else "dissection")
        assert entries[chosen[-1]] == min(entries.values())
        if out is not None:
            assert np.array_equal(np.sort(out), np.arange(len(free)))
