r"""Energy-descent Newton solver with load stepping.

Total potential energy at load parameter ``t`` in [0, 1]

.. math::

    E(z; t) = \Pi\big(u, p^*(u)\big) + \sum_k E_k(u, t), \qquad u = S z + g(t),

with the body's internal energy ``Pi`` (:class:`fem.solid.Solid`; in the mixed formulation the
pressure is eliminated by its exact stationarity condition, so ``E`` is the reduced energy of
``u``), extra terms ``E_k`` (:class:`EnergyTerm`: dead loads, adhesion, ...) and the constraint
map of :class:`fem.constraints.Constraints`.

One Newton iteration at fixed ``t``:

1. gradient ``R = dE/dz`` and a tangent ``K``: the symmetric u-p saddle-point matrix in the
   mixed case, linearised at (u, p_hat) with p_hat the pressure carried along by the Newton
   updates (SQP style, see :meth:`NewtonSolver._newton`; at p_hat = p*(u) its u-Schur
   complement is the Hessian of ``E``, the fallback model); one assembly at (u, p_hat) gives
   ``E`` and ``R`` at p*(u) too, exactly, since the energy is quadratic in p
   (:meth:`NewtonSolver._reduced_from_sqp`);
2. direction ``d`` from ``(K + mu D) d = -R`` with ``D = |diag K_uu|`` and ``mu = 0`` first;
   if ``d`` is not a descent direction (``R . d >= 0``: indefinite tangent, e.g. past a limit
   point) or the line search fails, ``mu`` grows by ``shift_factor`` until the shifted model is
   convex (its inertia, read off the symmetric factorisation, has no negative direction) and
   the line search succeeds (modified Newton / Levenberg-Marquardt, tending to scaled steepest
   descent); the next iteration starts from the shift :func:`next_shift` gives. That is
   what lets a step land on a new branch after a snap-through. With
   ``NewtonOptions.convex_models`` the unshifted tangent must be convex as well (its inertia is
   read off the same factorisation): the trust-region rule of a descent, which cannot converge
   onto a saddle, where the indefinite Newton step of a descent direction is drawn to the saddle
   near a fold and has to be pushed off it again (``on_unstable="perturb"``);
3. backtracking line search with the Armijo condition ``E(z + a d) <= E(z) + c a R.d`` (along
   the arc ``z + a d + a^2 d_c`` with the second-order correction d_c of the pressure
   equation, and a full step of a convex model also accepted when it cuts the model's residual
   by 10 %: the Maratos effect of the stiff incompressibility valley); a trial
   with ``J <= 0`` at any quadrature point has ``E = +inf`` and is cut. Near convergence
   energy differences drown in round-off; there the residual norm must decrease instead.
   With ``NewtonOptions.expansions`` an accepted full step is followed by doublings along the
   arc while the energy keeps dropping (for models known to be too stiff, e.g. a snap's
   convexified tangent).

At convergence the inertia of the last factorisation tells whether the equilibrium is stable
(recorded in :attr:`StepRecord.unstable_directions` unless ``record_stability=False``; on
demand :meth:`NewtonSolver.unstable_directions`). A symmetric start can converge to an unstable
(saddle) equilibrium, e.g. a compressed flat film past the wrinkling onset; with
``NewtonOptions(on_unstable="perturb")`` the solver then pushes the state along the lowest
eigenmode (:meth:`NewtonSolver.lowest_modes`) and descends again, onto the stable branch.

Converged when ``|R| <= rtol * max(|f_int|, |f_ext|) + atol`` where ``f_int`` is the internal
force on *all* displacement dofs (so it holds the reactions) and ``f_ext`` the extra terms'
gradient.

Load steps: from a converged state at ``t0`` the step to ``t1`` starts from the better (lower
energy, admissible) of the tangent predictor (linearised response to the increment of ``g`` and
of the loads) and the previous free unknowns; a step that fails is cut (``dt *= cut``), an easy
one lets ``dt`` grow. After too many cuts :class:`SolverFailed` is raised with the last
converged state: a half-converged state is never returned.

Linear solver: SuperLU (``scipy.sparse.linalg.splu``) in symmetric mode (diagonal pivots,
so the factorisation doubles as an inertia count) on a geometric nested-dissection ordering
(:mod:`fem.ordering`). Partial pivoting with COLAMD, SuperLU's default, fills several times
more on these saddle-point matrices; see ``reports/fem-timing.md``. UMFPACK is not used:
scikit-umfpack is not a dependency of the project.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh

from .constraints import Constraints
from .linalg import Permuted, symmetric_lu
from .ordering import nested_dissection
from .solid import Solid

__all__ = ["State", "EnergyTerm", "LinearLoad", "NewtonOptions", "NewtonSolver", "SolverFailed",
           "Solution", "StepRecord", "NEUTRAL"]

#: negative eigenvalues of the energy Hessian above -NEUTRAL x (mean |diagonal| of K_uu) are
#: those of a neutral mode and are not counted (:meth:`NewtonSolver._without_neutral`)
NEUTRAL = 1e-8


@dataclass
class State:
    """A state of the body at load parameter ``t``: full displacement dofs ``u`` (n_u) and
    pressure dofs ``p`` (n_p; empty for the displacement formulation)."""

    t: float
    u: np.ndarray
    p: np.ndarray

    def copy(self):
        return State(self.t, self.u.copy(), self.p.copy())


class EnergyTerm:
    """An extra energy contribution E(u, t) on the displacement dofs (length n_u, node-major).

    Subclasses implement ``energy(u, t) -> float`` (``np.inf`` rejects the state) and
    ``derivatives(u, t) -> (gradient, hessian)`` with the gradient a length-n_u array and the
    Hessian a scipy sparse (n_u x n_u) matrix or None (zero). Positions in the deformed
    configuration are ``solid.node_positions + u.reshape(-1, 2)``.
    """

    def energy(self, u, t):
        raise NotImplementedError

    def derivatives(self, u, t):
        raise NotImplementedError


class LinearLoad(EnergyTerm):
    """Dead load: E = -ramp(t) f . u (f: consistent nodal forces, e.g. Solid.surface_load)."""

    def __init__(self, f, ramp: Callable[[float], float] = lambda t: t):
        self.f, self.ramp = np.asarray(f, dtype=float), ramp

    def energy(self, u, t):
        return -self.ramp(t) * float(self.f @ u)

    def derivatives(self, u, t):
        return -self.ramp(t) * self.f, None


@dataclass
class NewtonOptions:
    """Tolerances and step control (defaults suit the scenes of this project)."""

    rtol: float = 1e-10            # residual relative to max(|f_int|, |f_ext|)
    atol: float | None = None      # default (1e-12 max G + 1e-15 max lam) * (body size)
    max_iterations: int = 40
    armijo: float = 1e-4
    max_backtracks: int = 30
    shift_initial: float = 1e-4    # first mu tried after mu = 0 fails
    shift_factor: float = 10.0
    max_shifts: int = 8
    dt_initial: float = 1.0
    dt_min: float = 1e-6
    dt_max: float = 1.0
    cut: float = 0.5
    grow: float = 1.5
    easy_iterations: int = 5       # grow dt after a step that took at most this many
    max_cuts: int = 20             # consecutive cuts allowed before giving up
    predictor: str = "tangent"     # "tangent" or "none"
    record_stability: bool = True  # count negative Hessian eigenvalues at each converged step
    on_unstable: str = "accept"    # at an unstable equilibrium: "accept" (record it) or "perturb"
    perturbation: float = 1e-2     # "perturb": amplitude along the lowest mode / smallest element size
    max_branch_switches: int = 3
    convex_models: bool = False    # shift an unshifted tangent with a negative eigenvalue too
    ordering: str = "nested_dissection"   # or a SuperLU permc_spec, e.g. "MMD_AT_PLUS_A"
    expansions: int = 0            # doublings tried past an accepted full step while E drops
    iteration_budget: int = 0      # > 0: solve() fails once its load steps, accepted or not, have
                                   # spent this many Newton iterations short of t_end
    chord_contraction: float = 0.0   # > 0: reuse the last factorisation while each step cuts the
                                     # residual by this factor (NewtonSolver._chord_allowed)


@dataclass
class StepRecord:
    """One attempted load step: ``t0 -> t1``, accepted or not, with its Newton history
    (``residuals``, ``energies``, ``step_lengths``, ``shifts`` per iteration)."""

    t0: float
    t1: float
    accepted: bool
    reason: str = ""
    residuals: list = field(default_factory=list)
    energies: list = field(default_factory=list)
    step_lengths: list = field(default_factory=list)
    shifts: list = field(default_factory=list)
    min_J: float = float("nan")
    unstable_directions: int | None = None   # negative Hessian eigenvalues at the end (None: unknown)
    branch_switches: int = 0                 # times an unstable equilibrium was left (on_unstable)

    @property
    def iterations(self):
        return len(self.step_lengths)


@dataclass
class Solution:
    """Result of :meth:`NewtonSolver.solve`: final ``state``, every attempted step (``steps``),
    and the states at accepted steps if asked for (``states``)."""

    state: State
    steps: list
    states: list

    @property
    def accepted_steps(self):
        return [s for s in self.steps if s.accepted]

    @property
    def newton_iterations(self):
        return [s.iterations for s in self.accepted_steps]

    @property
    def load_steps(self):
        return [s.t1 for s in self.accepted_steps]

    @property
    def n_cuts(self):
        return sum(not s.accepted for s in self.steps)


class SolverFailed(RuntimeError):
    """The load path could not be followed. ``last_state`` is the last converged state,
    ``t_reached`` its load parameter, ``history`` every attempted :class:`StepRecord`."""

    def __init__(self, message, last_state, t_reached, history):
        super().__init__(message)
        self.last_state, self.t_reached, self.history = last_state, t_reached, history


class _StepFailed(Exception):
    pass


def next_shift(mu, alpha, o):
    """The Levenberg-Marquardt shift the next iteration starts from, by the step length ``alpha``
    the line search accepted at shift ``mu``: a full step lowers it by ``o.shift_factor`` (to
    none below ``o.shift_initial``), a step of at least a quarter keeps it and a shorter one
    raises it by the same factor: the trust-region rule, with the step length standing for the
    ratio of actual to predicted decrease. A shift lowered after every shifted step (by two
    decades, or one after a cut step) makes the next iteration factorise a model shifted too
    weakly, whose step the line search then cuts short; ``fem-jkr-R200`` of
    ``fem_vs_lattice.studies.benchmarks.paths`` counts the descents' factorisations."""
    if mu == 0.0:
        return 0.0
    if alpha >= 1.0:
        return mu / o.shift_factor if mu / o.shift_factor >= o.shift_initial else 0.0
    return mu if alpha >= 0.25 else mu * o.shift_factor


class NewtonSolver:
    """Follows the equilibrium path of ``solid`` under ``constraints`` and extra ``terms``
    as the load parameter goes from the state's ``t`` to ``t_end``.

    Public pieces a scene uses: :meth:`solve`, :meth:`equilibrate` (one load value),
    :meth:`initial_state`, :meth:`total_energy`, :meth:`internal_force` (reactions),
    :meth:`tangent`, :meth:`unstable_directions` and :meth:`lowest_modes` (stability /
    bifurcation analysis).
    Timings of assembly and linear algebra accumulate in :attr:`timings` (seconds).
    """

    def __init__(self, solid: Solid, constraints: Constraints, terms: Sequence[EnergyTerm] = (),
                 options: NewtonOptions | None = None):
        if constraints.n_u != solid.n_u:
            raise ValueError(f"constraints are for {constraints.n_u} dofs, the solid has {solid.n_u}")
        self.solid, self.constraints = solid, constraints
        self.terms = list(terms)
        self.options = options or NewtonOptions()
        if self.options.predictor not in ("tangent", "none"):
            raise ValueError(f"predictor must be 'tangent' or 'none', got {self.options.predictor!r}")
        if self.options.on_unstable not in ("accept", "perturb"):
            raise ValueError(f"on_unstable must be 'accept' or 'perturb', got {self.options.on_unstable!r}")
        self.n_free_u = constraints.n_free
        self.n_unknowns = self.n_free_u + solid.n_p
        self.dof_map = np.concatenate([constraints.dof_map, self.n_free_u + np.arange(solid.n_p)])
        size = float(np.ptp(solid.node_positions, axis=0).max())
        # default: a force far below any physical one, but above the round-off floor of the
        # residual, which grows with lam (p = lam ln J carries lam times the error of ln J)
        self.atol = (self.options.atol if self.options.atol is not None
                     else 1e-12 * float(solid.G.max()) * size + 1e-15 * float(solid.lam.max()) * size)
        self._S = None
        self._perm = None
        self._perm_pattern = None
        self._h_min = None
        self._lu_converged, self._lu_state = None, None
        self.timings = {"assembly": 0.0, "factorization": 0.0, "solve": 0.0, "line_search": 0.0}
        self.counts = {"assembly": 0, "factorization": 0, "chord": 0}

    # ------------------------------------------------------------------ states and energies
    def _pressure(self, u):
        return self.solid.pressure_for(u)

    def state_from(self, z, t):
        """State at load t from free unknowns z (pressure from its stationarity condition)."""
        u = self.constraints.expand(z, t)
        if self.solid.min_jacobian(u) <= 0:
            raise _StepFailed("J <= 0 at a quadrature point")
        return State(t, u, self._pressure(u))

    def initial_state(self, t=0.0):
        """Free unknowns zero, prescribed values at t (the reference state for g(0) = 0)."""
        return self.state_from(np.zeros(self.n_free_u), t)

    def total_energy(self, state):
        """E = Pi(u, p) + sum_k E_k(u, t); +inf for an inadmissible state."""
        E = self.solid.energy(state.u, state.p)
        if not np.isfinite(E):
            return np.inf
        for term in self.terms:
            E += term.energy(state.u, state.t)
            if not np.isfinite(E):
                return np.inf
        return float(E)

    def _trial(self, z, t):
        """(state, energy) at z; energy inf (state None) when J <= 0 anywhere."""
        u = self.constraints.expand(z, t)
        if self.solid.min_jacobian(u) <= 0:
            return None, np.inf
        state = State(t, u, self._pressure(u))
        return state, self.total_energy(state)

    def _selection(self):
        if self._S is None:
            self._S = self.constraints.selection_matrix()
        return self._S

    def _evaluate(self, state, order=2):
        """Reduced gradient R, tangent K (order 2) and the force scale of ``state``."""
        tic = time.perf_counter()
        E, R, K, g_full = self.solid.assemble(state.u, state.p, order=order, dof_map=self.dof_map,
                                              full_gradient=True)
        scale = float(np.linalg.norm(g_full[:self.solid.n_u]))
        ext_norm = 0.0
        if self.terms:
            S = self._selection()
            g_ext = np.zeros(self.solid.n_u)
            H_ext = None
            for term in self.terms:
                E += term.energy(state.u, state.t)
                g, H = term.derivatives(state.u, state.t)
                g_ext += g
                if H is not None and order >= 2:
                    H_ext = H if H_ext is None else H_ext + H
            ext_norm = float(np.linalg.norm(g_ext))
            R = R.copy()
            R[:self.n_free_u] += self.constraints.reduce_vector(g_ext)
            if H_ext is not None:
                H_red = (S.T @ sp.csr_matrix(H_ext) @ S).tocsr()
                if self.solid.n_p:
                    H_red = sp.block_diag([H_red, sp.csr_matrix((self.solid.n_p, self.solid.n_p))])
                K = (K + H_red).tocsr()
        self.timings["assembly"] += time.perf_counter() - tic
        self.counts["assembly"] += 1
        return E, R, K, max(scale, ext_norm)

    def internal_force(self, state):
        """Internal force dPi/du on every displacement dof (reactions at prescribed dofs)."""
        _, g, _ = self.solid.assemble(state.u, state.p, order=1)
        return g[:self.solid.n_u]

    # ------------------------------------------------------------------ linear algebra
    def _factorize(self, A):
        """`fem.linalg.symmetric_lu` of A in the fill-reducing order of `_ordering`: returns
        (lu, inertia) where ``inertia()`` is the number of negative eigenvalues of the energy
        Hessian (the tangent's count minus n_p, Haynsworth), or None where SuperLU pivoted off
        the diagonal. ``lu.solve`` works in the original numbering."""
        tic = time.perf_counter()
        perm = self._ordering(A)
        lu, negative = symmetric_lu(self._permuted(A, perm), permc_spec="NATURAL")
        n_p = self.solid.n_p
        self.timings["factorization"] += time.perf_counter() - tic
        self.counts["factorization"] += 1
        return Permuted(lu, perm), lambda: None if negative() is None else negative() - n_p

    def _permuted(self, A, perm):
        """P A P^T as CSC; for a matrix with the cached pattern only its data is gathered."""
        A = A.tocsr()
        key = self._perm_pattern
        if key is not None and key[0].shape == A.indptr.shape and np.array_equal(key[0], A.indptr) \
                and np.array_equal(key[1], A.indices):
            _, _, gather, template = key
            return sp.csc_matrix((A.data[gather], template.indices, template.indptr), shape=A.shape)
        marker = sp.csr_matrix((np.arange(1, A.nnz + 1, dtype=float), A.indices, A.indptr), shape=A.shape)
        template = marker[perm][:, perm].tocsc()
        template.sort_indices()
        gather = template.data.astype(np.int64) - 1
        self._perm_pattern = (A.indptr.copy(), A.indices.copy(), gather, template)
        return sp.csc_matrix((A.data[gather], template.indices, template.indptr), shape=A.shape)

    def _ordering(self, A):
        """The fill-reducing permutation of the reduced unknowns, computed once (the pattern is
        fixed) and then applied to every matrix, which SuperLU factorises in its natural order:
        the geometric nested dissection, or SuperLU's own ordering ``NewtonOptions.ordering``
        (e.g. "MMD_AT_PLUS_A") of the first matrix. Recomputing the minimum-degree ordering costs
        about a fifth of each factorisation of the paper's JKR tangents (4,970 unknowns), and the
        fill of the reused one is the same."""
        if self._perm is None or len(self._perm) != A.shape[0]:
            if self.options.ordering == "nested_dissection":
                xy_u = self.solid.node_positions[self.constraints.free_dofs // 2]
                xy_p = self.solid.mesh.p[:, self.solid.p_vertex].T
                self._perm = nested_dissection(A, np.vstack([xy_u, xy_p]))
            else:
                self._perm = np.argsort(symmetric_lu(A, permc_spec=self.options.ordering)[0].perm_c)
        return self._perm

    def _solve(self, lu, b):
        tic = time.perf_counter()
        x = lu.solve(b)
        self.timings["solve"] += time.perf_counter() - tic
        return x

    def follow_moves(self, u, p, dofs, moves):
        """``(u, p)`` with the displacement dofs ``dofs`` (full numbering) moved by ``moves`` and
        every other unknown following by the linear response of the last factorised tangent (the
        minimiser of its quadratic model under those prescribed moves; the pressure included).
        A predictor's local correction that would otherwise distort the elements around the moved
        dofs. Unchanged where no factorisation is held; prescribed dofs are skipped."""
        lu = self._lu_converged
        m = self.constraints.dof_map[np.asarray(dofs)]
        keep = m >= 0
        m, moves = m[keep], np.asarray(moves, dtype=float)[keep]
        m, first = np.unique(m, return_index=True)
        if lu is None or not len(m):
            return u, p
        E = np.zeros((self.n_unknowns, len(m)))
        E[m, np.arange(len(m))] = 1.0
        columns = np.column_stack([self._solve(lu, E[:, j]) for j in range(len(m))])
        try:
            multipliers = np.linalg.solve(columns[m], moves[first])
        except np.linalg.LinAlgError:
            return u, p
        d = columns @ multipliers
        if not np.all(np.isfinite(d)):
            return u, p
        du = np.zeros(self.solid.n_u)
        free = self.constraints.dof_map >= 0
        du[free] = d[self.constraints.dof_map[free]]
        return u + du, p + d[self.n_free_u:]

    def tangent(self, state):
        """Tangent (Hessian) matrix on the reduced unknowns [free u, p] at ``state``: the
        symmetric saddle-point matrix [[K_uu, K_up], [K_pu, K_pp]] for the mixed formulation
        (its first :attr:`n_free_u` rows are displacement), K_uu otherwise; extra terms included."""
        return self._evaluate(state, order=2)[2]

    def _negative_count(self, A):
        """Number of negative eigenvalues of the symmetric matrix A (Sylvester's law of inertia
        on the symmetric-pivoting factorisation of :meth:`_factorize`); None if SuperLU had to
        pivot off the diagonal."""
        n_negative = self._factorize(A)[1]()
        return None if n_negative is None else n_negative + self.solid.n_p

    def unstable_directions(self, state, K=None):
        """Number of negative eigenvalues of the energy Hessian (the Schur complement in the
        mixed case: by Haynsworth inertia additivity, the tangent's count minus n_p, since
        K_pp = -M_{1/lam} is negative definite). 0 means the state is stable."""
        K = self.tangent(state) if K is None else K
        n = self._negative_count(K)
        return None if n is None else self._without_neutral(K, n - self.solid.n_p)

    def _without_neutral(self, K, n_negative):
        """The count ``n_negative`` of the tangent ``K``'s negative directions without those of
        a neutral mode: where it is positive, K + NEUTRAL s B (s the mean |diagonal| of K_uu, B
        the identity on the displacements) is factorised once more and its count taken.

        Rule: an instability this weak (a wrinkled cell's nearly free mode once the indenter
        barely holds it) releases about as little energy as the total energy's round-off before
        the incompressibility's quartic cost stops it: a push along the mode raises the energy
        both ways and a descent comes back to the same state, so it cannot be left. A real
        instability (the snaps) is orders of magnitude stronger; the stable states' softest
        modes are stiffer than the bound too. The lattice's rule (``lattice.newton_min.NEUTRAL``)
        is the same with its own bound. Measured by ``tests/test_fem_newton.py`` for the count;
        the case that set the bound is the preload map's published-protocol point at eps 0.1,
        strain 0.025 (``reports/data/pulloff-preload-fem-eps0.1-published.json``)."""
        if not n_negative:
            return n_negative
        scale, B = self._eigen_metric(K)
        shifted = self._factorize((K + NEUTRAL * scale * B).tocsc())[1]()
        return n_negative if shifted is None else shifted

    def _eigen_metric(self, K):
        """(s, B) of the stability's eigenproblem K x = omega B x: s the mean |diagonal| of K_uu,
        the scale of the eigenvalues (bounds and shifts are set relative to it), and B the
        identity on the displacement unknowns, zero on the pressures."""
        n_u = self.n_free_u
        B = sp.diags(np.concatenate([np.ones(n_u), np.zeros(K.shape[0] - n_u)])).tocsc()
        return float(np.abs(K.diagonal()[:n_u]).mean()), B

    def lowest_modes(self, state, k=6):
        """The k algebraically smallest eigenvalues of the energy Hessian w.r.t. the free
        displacement unknowns, K_uu - K_up K_pp^{-1} K_pu (the Schur complement; K_uu for the
        displacement formulation): K x = omega B x with B = diag(I_u, 0_p), by shift-invert
        Lanczos about a shift sigma below the lowest eigenvalue. sigma is found from inertia
        counts of K - sigma B (no eigenvalue below sigma). A negative omega means the state is
        unstable. Returns (omega, modes), modes as full displacement vectors (n_u x k)."""
        K = self.tangent(state).tocsc()
        n_u = self.n_free_u
        scale, B = self._eigen_metric(K)
        sigma = -1e-8 * scale
        for _ in range(60):
            n_below = self._negative_count((K - sigma * B).tocsc())
            if n_below is not None and n_below - self.solid.n_p <= 0:
                break
            sigma = 4.0 * sigma
        v0 = np.random.default_rng(0).standard_normal(K.shape[0])     # reproducible Lanczos start
        omega, vecs = eigsh(K, k=k, M=B, sigma=sigma, which="LM", v0=v0)
        order = np.argsort(omega)
        omega, vecs = omega[order], vecs[:n_u, order]
        return omega, self.constraints.selection_matrix() @ vecs

    # ------------------------------------------------------------------ Newton at fixed t
    def equilibrate(self, state, t=None, record: StepRecord | None = None,
                    options: NewtonOptions | None = None):
        """Newton with energy line search from ``state`` at load ``t`` (default state.t), with
        ``options`` for this call (default: the solver's); with ``on_unstable="perturb"`` an
        unstable equilibrium is left along its lowest mode and descended from again. Returns the
        converged State; raises SolverFailed if it does not converge."""
        t = state.t if t is None else t
        rec = record if record is not None else StepRecord(state.t, t, False)
        try:
            start, _ = self._trial(self.constraints.restrict(state.u), t)
            if start is None:
                raise _StepFailed("the starting state has J <= 0")
            out = self._newton(start, rec, o=options)
            if (options or self.options).on_unstable == "perturb":
                out = self._leave_unstable(out, rec, o=options)
        except _StepFailed as exc:
            rec.reason = str(exc)
            raise SolverFailed(f"no equilibrium at t={t}: {exc}", state, state.t, [rec]) from None
        rec.accepted = True
        return out

    def _newton(self, state, rec: StepRecord, p_hat=None, o: NewtonOptions | None = None):
        """Newton iterations at fixed t from ``state``; returns the converged State.

        Mixed formulation, SQP style: the direction comes from the saddle-point tangent at
        (u, p_hat), with p_hat a pressure estimate carried along by the Newton updates
        (p_hat += a dp). Linearising at p*(u) instead would be the Newton step of the reduced
        energy itself, but p*(u) = lam Proj(ln J) amplifies any volume error by lam, which makes
        that tangent badly indefinite away from the solution; p_hat stays O(G). Every step must
        still decrease the (exact, reduced) energy E(u) = Pi(u, p*(u)) + extra terms, and if the
        SQP model gives no acceptable step, the reduced-energy model (p_hat = p*(u)) is tried.
        """
        o = o or self.options
        t = state.t
        mixed = self.solid.mixed
        z = self.constraints.restrict(state.u)
        p_hat = state.p.copy() if p_hat is None else p_hat
        lu, mu, inertia_last = None, 0.0, None
        mu_next = 0.0                    # the shift the next iteration starts from
        for it in range(o.max_iterations + 1):
            if mixed:
                E, R, K_sqp, R_sqp, scale = self._reduced_from_sqp(state, p_hat)
            else:
                E, R, K, scale = self._evaluate(state, order=2)
            rnorm = float(np.linalg.norm(R[:self.n_free_u]))
            rec.residuals.append(rnorm)
            rec.energies.append(E)
            if not np.isfinite(rnorm):
                raise _StepFailed("non-finite residual")
            if rnorm <= o.rtol * scale + self.atol:
                rec.min_J = self.solid.min_jacobian(state.u)
                # stability from the last factorisation (at the previous iterate), when asked for
                if (o.record_stability or o.on_unstable == "perturb") and it > 0 and mu == 0.0 \
                        and inertia_last is not None:
                    rec.unstable_directions = self._without_neutral(K, inertia_last())
                # the last factorisation was at the previous iterate, close to this state:
                # the tangent predictor of the next step reuses it (None: factorise afresh)
                self._lu_converged = lu if it > 0 else None
                return state
            if it == o.max_iterations:
                break
            noise = 1e-11 * (self.solid.energy_magnitude(state.u, state.p) + abs(E))
            accepted = None
            if self._chord_allowed(rec, lu, mu, o):
                accepted = self._chord_step(lu, inertia_last, z, t, E, R, R_sqp if mixed else R,
                                            p_hat if mixed else state.p, rnorm, noise, o)
            if accepted is None:
                for model in (("sqp", "reduced") if mixed else ("reduced",)):
                    if mixed and model == "sqp":
                        p_model, R_model, K = p_hat, R_sqp, K_sqp
                    elif mixed:
                        p_model = state.p
                        _, R_model, K, _ = self._evaluate(State(t, state.u, p_model), order=2)
                    else:
                        p_model, R_model = state.p, R
                    D = None
                    for attempt in range(o.max_shifts + 1):
                        mu = mu_next if attempt == 0 else (mu * o.shift_factor if mu > 0 else o.shift_initial)
                        A = K
                        if mu > 0:
                            if D is None:
                                dg = np.abs(K.diagonal())
                                dg[self.n_free_u:] = 0.0
                                dg[:self.n_free_u] = np.maximum(dg[:self.n_free_u], 1e-12 * dg[:self.n_free_u].max())
                                D = sp.diags(dg)
                            A = (K + mu * D).tocsr()
                        try:
                            lu, inertia = self._factorize(A)
                        except RuntimeError:          # exactly singular
                            continue
                        inertia_last = inertia
                        convex_only = mu > 0 or o.convex_models
                        n_negative = inertia() if convex_only else None
                        if convex_only and n_negative is not None and n_negative > 0:
                            continue                  # the model must be convex: shift (more)
                        accepted = self._step_along(lu, inertia, z, t, E, R, R_model, p_model, rnorm, noise, o)
                        if accepted is not None:
                            break
                    if accepted is not None:
                        break
            if accepted is None:
                raise _StepFailed(f"no descent step found after {o.max_shifts} shifts (iteration {it})")
            z, state, alpha, p_hat = accepted
            mu_next = next_shift(mu, alpha, o)
            rec.step_lengths.append(alpha)
            rec.shifts.append(mu)
        raise _StepFailed(f"not converged in {o.max_iterations} iterations "
                          f"(|R| = {rec.residuals[-1]:.3e}, target {o.rtol * scale + self.atol:.3e})")

    @staticmethod
    def _chord_allowed(rec, lu, mu, o):
        """The chord rule (modified Newton, Shamanskii's): the last factorisation, unshifted, is
        used again while each full step it gave cut the residual by ``o.chord_contraction``
        or more. Such a contraction puts the iterate deep in Newton's quadratic basin, where the
        factorisation's own error shrinks the residual by about the same factor per solve, so a
        second factorisation buys nothing; the inertia the step's stability is read from is then
        that of the earlier iterate, just as close to the equilibrium."""
        return (o.chord_contraction > 0 and lu is not None and mu == 0.0 and len(rec.residuals) >= 2
                and rec.step_lengths and rec.step_lengths[-1] >= 1.0
                and rec.residuals[-1] <= o.chord_contraction * rec.residuals[-2])

    def _chord_step(self, lu, inertia, z, t, E, R, R_model, p_model, rnorm, noise, o):
        """`_step_along` the last factorisation (`_chord_allowed`), counted as a chord step."""
        accepted = self._step_along(lu, inertia, z, t, E, R, R_model, p_model, rnorm, noise, o)
        if accepted is not None:
            self.counts["chord"] += 1
        return accepted

    def _step_along(self, lu, inertia, z, t, E, R, R_model, p_model, rnorm, noise, o):
        """The line-searched step along the solution of the factorised model ``lu`` for the
        residual ``R_model`` (with the pressure's second-order correction): (z, state, alpha,
        p_hat), or None if it is no descent direction of the energy or the line search refuses
        it. ``inertia``: the model's negative-direction count, for the line search's full-step
        rule."""
        d = self._solve(lu, -R_model)
        slope = float(R[:self.n_free_u] @ d[:self.n_free_u])   # dE along du
        if not np.all(np.isfinite(d)) or slope >= 0:
            return None
        dz_c, dp_c = self._second_order_correction(lu, z, p_model, d, t)
        return self._line_search(z, d[:self.n_free_u], dz_c, t, E, slope, rnorm, noise, convex=inertia,
                                 p_model=p_model, dp=d[self.n_free_u:], dp_c=dp_c,
                                 rmodel=float(np.linalg.norm(R_model)), o=o)

    def _reduced_from_sqp(self, state, p_hat):
        """One assembly at (u, p_hat) gives both the SQP model (its gradient and tangent) and the
        reduced energy at p*(u) = ``state.p`` with its gradient: the energy is quadratic in p,
        Pi(u, p) = A(u) + p.b(u) - p.M p / 2, so with delta = p* - p_hat, exactly,
        E(p*) = E(p_hat) + R_p.delta + delta.K_pp delta / 2 and R_u(p*) = R_u(p_hat) + K_up delta.
        The force scale is that at p_hat (the same as at p* once converged). Returns
        (E, R, K_sqp, R_sqp, scale), R with a zero pressure part."""
        E_sqp, R_sqp, K_sqp, scale = self._evaluate(State(state.t, state.u, p_hat), order=2)
        n = self.n_free_u
        shift = np.zeros(self.n_unknowns)
        shift[n:] = state.p - p_hat
        K_shift = K_sqp @ shift
        R = np.zeros_like(R_sqp)
        R[:n] = R_sqp[:n] + K_shift[:n]
        E = E_sqp + float(R_sqp[n:] @ shift[n:]) + 0.5 * float(K_shift[n:] @ shift[n:])
        return E, R, K_sqp, R_sqp, scale

    def _second_order_correction(self, lu, z, p, d, t):
        """Mixed formulation: the Newton step satisfies the pressure equation
        b(u) - M p = 0 only to first order; its second-order error at u + du is removed by
        one more solve with the same factorisation, A [du_c, dp_c] = -[0, b(u + du) - M (p + dp)]
        (the SQP second-order correction). The line search then follows the arc
        z + a dz + a^2 dz_c, which stays near the stiff incompressibility valley instead of
        leaving it by O(|du|^2) (an energy cost ~ lam |du|^4 that would force tiny steps).
        Returns (dz_c, dp_c) or (None, None)."""
        if not self.solid.mixed:
            return None, None
        u1 = self.constraints.expand(z + d[:self.n_free_u], t)
        if self.solid.min_jacobian(u1) <= 0:
            return None, None
        p1 = p + d[self.n_free_u:]
        rhs = np.zeros_like(d)
        rhs[self.n_free_u:] = -(self.solid.pressure_rhs(u1) - self.solid.pressure_mass() @ p1)
        corr = self._solve(lu, rhs)
        if not np.all(np.isfinite(corr)):
            return None, None
        return corr[:self.n_free_u], corr[self.n_free_u:]

    def _line_search(self, z, dz, dz_c, t, E0, slope, rnorm0, noise, convex=None,
                     p_model=None, dp=None, dp_c=None, rmodel=None, o=None):
        """Backtracking along z + a dz + a^2 dz_c. Accepted: the Armijo condition on E; in the
        round-off regime a decrease of |grad E|; and for the full step of a convex model also a
        10 % decrease of the model's residual even if E rose (the Maratos effect of the stiff
        incompressibility valley: E's quadratic model is accurate only in a tiny neighbourhood
        there while Newton's step is right; stability is checked at convergence anyway).
        Returns (z, state, alpha, p_hat) or None."""
        o = o or self.options
        tic = time.perf_counter()

        def p_hat_at(alpha, state):
            if not self.solid.mixed or dp is None:
                return state.p.copy()
            p = p_model + alpha * dp
            return p + alpha**2 * dp_c if dp_c is not None else p

        try:
            alpha = 1.0
            roundoff = -slope < noise
            for _ in range(o.max_backtracks):
                z_trial = z + alpha * dz
                if dz_c is not None:
                    z_trial = z_trial + alpha**2 * dz_c
                state, E = self._trial(z_trial, t)
                if state is not None and alpha == 1.0 and not roundoff and \
                        E > E0 + o.armijo * slope and convex is not None and convex() == 0:
                    ph = p_hat_at(alpha, state)
                    _, R, _, _ = self._evaluate(State(t, state.u, ph), order=1)
                    r_ref = rmodel if rmodel is not None else rnorm0
                    if np.linalg.norm(R) < 0.9 * r_ref:
                        return z_trial, state, alpha, ph
                if state is not None:
                    if roundoff:
                        _, R, _, _ = self._evaluate(state, order=1)
                        if np.linalg.norm(R[:self.n_free_u]) < rnorm0:
                            return z_trial, state, alpha, p_hat_at(alpha, state)
                    elif E <= E0 + o.armijo * alpha * slope:
                        if alpha == 1.0 and o.expansions:
                            return self._expand(z, dz, dz_c, t, z_trial, state, E, p_hat_at, o.expansions)
                        return z_trial, state, alpha, p_hat_at(alpha, state)
                # quadratic model of E along d (safeguarded); plain halving if inadmissible
                if np.isfinite(E) and not roundoff:
                    denom = 2.0 * (E - E0 - slope * alpha)
                    a_new = -slope * alpha**2 / denom if denom > 0 else 0.5 * alpha
                    alpha = float(np.clip(a_new, 0.1 * alpha, 0.5 * alpha))
                else:
                    alpha *= 0.5
            return None
        finally:
            self.timings["line_search"] += time.perf_counter() - tic

    def _expand(self, z, dz, dz_c, t, z1, state1, E1, p_hat_at, expansions):
        """Past an accepted full step, doublings a = 2, 4, ... along the same arc while the
        energy keeps dropping (at most ``expansions``): a model that overestimates the
        curvature (e.g. a convexified tangent while a contact zips shut) gives steps far too
        short, and one more energy evaluation is much cheaper than one more factorisation.
        Returns the lowest-energy point as (z, state, alpha, p_hat)."""
        best = (z1, state1, 1.0, E1)
        alpha = 1.0
        for _ in range(expansions):
            alpha *= 2.0
            z_trial = z + alpha * dz + (alpha**2 * dz_c if dz_c is not None else 0.0)
            state, E = self._trial(z_trial, t)
            if state is None or not E < best[3]:
                break
            best = (z_trial, state, alpha, E)
        return best[0], best[1], best[2], p_hat_at(best[2], best[1])

    def _leave_unstable(self, state, rec, o: NewtonOptions | None = None):
        """If ``state`` is an unstable equilibrium (a negative Hessian eigenvalue), leave it along
        the lowest mode and descend again, so the path continues on a stable branch (e.g. the
        wrinkled one past the onset of a surface instability).

        The first departure is a small push (``perturbation`` times the smallest element size):
        it selects the branch next to the saddle. A descent that lands on a saddle again (or
        whose push fell back onto it) is in a flat valley, where each small push gains next to
        nothing and the descent lands on the next near-stationary point (a wrinkled film drifting
        under a wide indenter, saddle after saddle). From such a saddle the mode is
        followed down as far as the energy falls (:meth:`_down_the_mode`, the line search along
        a direction of negative curvature) before descending."""
        o = o or self.options
        if self._h_min is None:
            x = self.solid.mesh.p[:, self.solid.mesh.t]
            area = 0.5 * np.abs((x[0, 1] - x[0, 0]) * (x[1, 2] - x[1, 0]) - (x[0, 2] - x[0, 0]) * (x[1, 1] - x[1, 0]))
            self._h_min = float(np.sqrt(area.min()))
        step = o.perturbation * self._h_min
        for switch in range(o.max_branch_switches):
            n_unstable = rec.unstable_directions
            if n_unstable is None:
                n_unstable = self.unstable_directions(state)
            if n_unstable is None or n_unstable <= 0:
                return state
            _, modes = self.lowest_modes(state, k=1)
            mode = modes[:, 0] / np.abs(modes[:, 0]).max()
            E0 = self.total_energy(state)
            rec.branch_switches += 1
            rec.unstable_directions = None       # counted afresh for the new equilibrium
            new = None
            if switch == 0:
                for sign in (1.0, -1.0):
                    trial = State(state.t, state.u + sign * step * mode, state.p)
                    if self.solid.min_jacobian(trial.u) > 0:
                        break
                new = self._newton(self._trial(self.constraints.restrict(trial.u), state.t)[0], rec, o=o)
            if new is None or self.total_energy(new) >= E0:
                start = self._down_the_mode(state, mode, E0, step)
                if start is None:
                    raise _StepFailed("perturbing an unstable equilibrium did not lower the energy")
                rec.unstable_directions = None
                new = self._newton(start, rec, o=o)
                if self.total_energy(new) >= E0:
                    raise _StepFailed("perturbing an unstable equilibrium did not lower the energy")
            state = new
        raise _StepFailed(f"still unstable after {o.max_branch_switches} branch switches")

    def _down_the_mode(self, state, mode, E0, step, doublings=60):
        """The lowest-energy state on the line ``state.u + a mode``, a = +-step, +-2 step, ...
        doubling while the energy does not rise (beyond its round-off) and no element inverts (at
        most ``doublings`` times each way), if it is below ``E0``; else None. An unstable
        equilibrium's energy falls along its lowest mode both ways (negative curvature); how far it
        keeps falling is decided by the higher-order terms."""
        z0 = self.constraints.restrict(state.u)
        dz = self.constraints.restrict(state.u + mode) - z0
        best, best_E = None, E0
        noise = 1e-13 * abs(E0)
        for sign in (1.0, -1.0):
            a, last_E = sign * step, E0
            for _ in range(doublings + 1):
                trial, E = self._trial(z0 + a * dz, state.t)
                if trial is None or not E <= last_E + noise:
                    break
                if E < best_E:
                    best, best_E = trial, E
                a, last_E = 2.0 * a, E
        return best

    # ------------------------------------------------------------------ load stepping
    def _predict(self, state, t1):
        """Start of the step to t1: the admissible one of lower energy among the tangent
        predictor and the previous free unknowns."""
        z0 = self.constraints.restrict(state.u)
        candidates = [self._trial(z0, t1) + (state.p.copy(),)]
        if self.options.predictor == "tangent" and t1 != state.t:
            dg = self.constraints.prescribed(t1) - self.constraints.prescribed(state.t)
            size = float(np.ptp(self.solid.node_positions, axis=0).max())
            eps = 1e-7 * size / max(float(np.abs(dg).max()), 1e-7 * size)
            probe = State(state.t + eps * (t1 - state.t), state.u + eps * dg, state.p)
            if self.solid.min_jacobian(probe.u) > 0:
                _, R0, _, _ = self._evaluate(state, order=1)
                _, R1, _, _ = self._evaluate(probe, order=1)
                lu = self._lu_converged
                if lu is None or self._lu_state is not state:
                    lu = self._factorize(self._evaluate(state)[2])[0]
                self._lu_converged, self._lu_state = lu, state
                d = self._solve(lu, -(R0 + (R1 - R0) / eps))
                if np.all(np.isfinite(d)):
                    z1 = z0 + d[:self.n_free_u]
                    p1 = state.p + d[self.n_free_u:]
                    candidates.append(self._trial(z1, t1) + (p1,))
                    dz_c, dp_c = self._second_order_correction(lu, z0, state.p, d, t1)
                    if dz_c is not None:
                        candidates.append(self._trial(z1 + dz_c, t1) + (p1 + dp_c,))
        admissible = [c for c in candidates if c[0] is not None]
        if not admissible:
            raise _StepFailed("every predictor has J <= 0 at a quadrature point")
        # the multiplier estimate: from the linearised step (SQP), not lam Proj(ln J)
        best = min(admissible, key=lambda c: c[1])
        return best[0], (best[2] if len(best) > 2 else state.p.copy())

    def solve(self, t_end=1.0, state: State | None = None, dt=None, keep_states=False,
              callback: Callable[[State], None] | None = None) -> Solution:
        """Follow the load path from ``state`` (default: equilibrium at t = 0) to ``t_end``
        with adaptive steps. Raises :class:`SolverFailed` if it cannot get there."""
        o = self.options
        steps = []
        if state is None:
            rec = StepRecord(0.0, 0.0, False)
            state = self.equilibrate(self.initial_state(0.0), record=rec)
            steps.append(rec)
        states = [state] if keep_states else []
        t = state.t
        dt = o.dt_initial if dt is None else dt
        cuts_in_row, first = 0, len(steps)
        direction = 1.0 if t_end >= t else -1.0
        while direction * (t_end - t) > 1e-12:
            # the load steps' own iterations, not those of the start's equilibrium
            spent = sum(r.iterations for r in steps[first:]) if o.iteration_budget else 0
            if o.iteration_budget and spent >= o.iteration_budget:
                raise SolverFailed(f"spent {spent} Newton iterations on {len(steps)} load steps, short "
                                   f"of t={t_end:.6g} at t={t:.6g} (iteration_budget "
                                   f"{o.iteration_budget}; last step dt = {dt:.3g})", state, t, steps)
            dt = min(dt, o.dt_max, abs(t_end - t))
            t1 = t + direction * dt
            if abs(t_end - t1) < 1e-12 * max(1.0, abs(t_end)):
                t1 = t_end
            rec = StepRecord(t, t1, False)
            steps.append(rec)
            try:
                start, p_hat = self._predict(state, t1)
                new_state = self._newton(start, rec, p_hat=p_hat)
                if o.on_unstable == "perturb":
                    new_state = self._leave_unstable(new_state, rec)
            except _StepFailed as exc:
                rec.reason = str(exc)
                cuts_in_row += 1
                dt *= o.cut
                if dt < o.dt_min or cuts_in_row > o.max_cuts:
                    raise SolverFailed(
                        f"load step failed at t={t:.6g} -> {t1:.6g} ({exc}); gave up after "
                        f"{cuts_in_row} consecutive cuts (dt = {dt:.3g}, dt_min = {o.dt_min:g})",
                        state, t, steps) from None
                continue
            rec.accepted = True
            state, t = new_state, t1
            self._lu_state = state
            cuts_in_row = 0
            if keep_states:
                states.append(state)
            if callback is not None:
                callback(state)
            if rec.iterations <= o.easy_iterations:
                dt *= o.grow
        return Solution(state=state, steps=steps, states=states)
