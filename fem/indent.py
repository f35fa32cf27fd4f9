r"""Indentation and retraction of a rigid adhesive cylinder on a neo-Hookean substrate (paper Sec. 4).

Plane strain, substrate only. Block [0, L] x [0, H]: bottom fixed, sides held in x. The indenter
(radius ``R``) starts with its lowest point ``initial_gap`` above the surface and moves in
displacement control; its depth ``d`` (positive down, 0 at the start) is the load parameter
``t`` of :class:`fem.newton.NewtonSolver`, so the centre is ``c(d) = (x_axis, H + initial_gap + R - d)``.
The adhesion is the distributed interaction (Ea) of :mod:`fem.adhesion_term`; the total energy

.. math::

    E(u; d) = \Pi(u) + \int_{\Gamma_{top}} \phi\big(|x(X) - c(d)| - R\big)\,dX

is minimised at every depth. The indenter force is its work conjugate,
``P = dE/dd = -dE_adh/dc_y`` (``P > 0`` compressive, the paper's Eq. 4).

Mirror symmetry (``symmetric=True``): a symmetric indenter on a symmetric block has a symmetric
equilibrium path, so only x in [0, L/2] is meshed with u_x = 0 on the axis x = 0 (exact, unless a
symmetry-breaking bifurcation occurred, which the full model would show); energies and forces are
doubled.

Depth steps (:class:`DepthSteps`): a step is rejected and halved (down to ``min``) while the
force or the adhesion energy changes by more than its tolerance, and grows after easy steps, so
the steps are small where the force changes fast; a step whose Newton run failed bounds the next
ones (:data:`NEWTON_REACH_GROWTH`). A step that can still be halved gets one Newton run (from
the start that converged last), the smallest step both starts (:meth:`_Advance.regular`).
Pull-in (approach) and pull-off (retraction) are instabilities: at the depth where the current
branch ends, the energy-descent Newton lands on the other branch. A change above tolerance that
persists at the smallest step is such a snap; it is accepted and marked (``jump``), and the path
goes on.

The stepping (:func:`follow_indentation`) works on any :class:`IndentationProblem`: the
homogeneous block built here (:func:`indent`) and the wrinkled periodic bilayer of
:mod:`fem.pulloff` go through the same code.

The FEM knows nothing about the contact half-width definition: :func:`indent` returns the
surface (current x and gap of the surface nodes) at every step, and evaluates
``contact_half_width(x, gap, equilibrium_gap, x_axis)`` if the caller passes one.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .adhesion_term import CylinderAdhesion
from .constraints import Constraints
from .export import write_vtu
from .files import read_pickle, write_pickle
from .material import NeoHookean
from .mesh import graded_rectangle
from .newton import NewtonOptions, NewtonSolver, SolverFailed, State, StepRecord
from .solid import Solid

__all__ = ["IndentationMesh", "DepthSteps", "SnapThrough", "IndentationFailed", "IndentationProblem",
           "indentation_problem", "indent", "follow_indentation", "path_tolerances", "default_newton_options"]


@dataclass
class IndentationMesh:
    """Graded mesh: ``contact_size`` (x spacing and first row height) for |x - x_axis| below
    ``contact_zone`` (default :meth:`default_contact_zone`), growing by ``growth`` to
    ``surface_size`` along the surface and to ``bulk_size`` (default H/8) with depth.

    The defaults are the coarsest measured to change the pull-off force of the paper's R = 200
    case by less than 0.2 % (against contact_size 0.5 / growth 1.25: twice the unknowns)."""

    contact_size: float = 1.0
    contact_zone: float | None = None
    surface_size: float = 20.0
    bulk_size: float | None = None
    growth: float = 1.4
    n_quadrature: int = 8           # Gauss points per surface facet for the adhesion integral

    @staticmethod
    def default_contact_zone(R):
        """0.3 R + 20: covers 1.5 x the largest contact half-width of the runs in this project
        (R = 20-400, depths to a compressive force of about the pull-off magnitude)."""
        return 0.3 * R + 20.0


#: After a depth step's Newton run fails (a step the caller then halves), the next steps are held
#: to the halved length, and that bound grows by this factor per accepted step. Without it the
#: step doubles after every success and fails again: on the Sec. 5.1 retraction (steps of 0.04
#: converge in 8 iterations, 0.08 not in 12) every accepted step cost one failed one.
NEWTON_REACH_GROWTH = 1.25


@dataclass
class DepthSteps:
    """Adaptive depth increments (length units).

    A step is rejected (and cut, down to ``min``) when the indenter force changes by more than
    ``max_force_change``, the adhesion energy by more than ``max_energy_change`` or the minimum
    gap over the surface by more than ``max_gap_change`` (this one keeps the steps small while
    the surface bulges towards the indenter before pull-in). After an accepted step the next one
    aims at 70 % of the tolerances (the changes are about linear in the step), within
    [1/2, ``grow``] times the last step and [``min``, ``max``]. Defaults:
    ``max_force_change = 0.2 F0`` with the force scale ``F0 = (G gamma^2 R)^(1/3)`` of an
    adhesive cylinder (7 % of the JKR pull-off force), ``max_energy_change = 4 gamma`` (about
    two length units of adhered surface per contact edge) per contact segment: with a contact
    edge gap given, the limit of a step is multiplied by the number of contact segments (runs
    of surface points with a gap below it) at both of its ends, the smaller count. Without that,
    a surface touching in n places would step n times shorter than one contact needs. (On the
    paper's Sec. 5.1 cell, 6 to 9 segments, the retraction's steps are not set by these limits:
    there the accepted steps of 0.02 changed force and energy by at most 6 % of them (69 % where
    a segment lets go); what sets them is how far Newton converges, see
    :data:`NEWTON_REACH_GROWTH`.) In exchange, a step across which the number of contact
    segments changes is rejected down to ``min``: one wrinkle snapping in or letting go among
    twenty changes the energy and force too little to be caught by the scaled limits, and must
    still be located and marked.

    ``jump_force`` (default ``max_force_change``): a step of size ``min`` (or a snap) whose force
    departs from the branch's linear trend by more than this is marked as a jump.
    ``adaptive=False``: fixed steps of ``initial``, nothing rejected, jumps still marked.
    """

    initial: float = 0.25
    min: float = 0.02
    max: float = 1.0
    max_force_change: float | None = None
    max_energy_change: float | None = None
    max_gap_change: float = 0.4
    jump_force: float | None = None
    grow: float = 2.0
    adaptive: bool = True
    max_steps: int = 5000


@dataclass
class SnapThrough:
    """How a snap (the regular Newton step failed at the smallest depth step: the branch has
    ended) is carried to the new branch: energy descent from the old configuration with the
    indenter at the new depth, first with the adhesion tangent convexified (keeping the fraction
    ``negative_curvature_kept`` of its negative parts), so that every iteration is a descent step
    while the contact zips shut or open, until ``|R| <= rtol`` x (force scale), then the exact
    tangent to full convergence (quadratic, and it gives the stability of the landing state).
    If either does not converge, another round starts from its last iterate (up to ``rounds``,
    the convex tolerance tightened by 10 each round).

    ``expansions``: during a snap, a full step that lowers the energy is followed by up to this
    many doublings along the same direction while the energy keeps dropping
    (:attr:`fem.newton.NewtonOptions.expansions`). The convexified model is stiffer than the
    body while the contact zips shut, so its steps are far too short, and an energy evaluation
    costs much less than a factorisation. Measured on the first pull-in of a 4-wave h = 4 cell
    (Gf/Gs = 100, strain 0.1, R = 2000, eps = 0.1; 9,000 unknowns): 94 factorisations without,
    10 with, the same landing energy to 10 digits."""

    rtol: float = 2e-3
    max_iterations: int = 300       # per round
    negative_curvature_kept: float = 0.5
    rounds: int = 4
    max_shifts: int = 8
    expansions: int = 6


class IndentationFailed(RuntimeError):
    """The path could not be followed; ``result`` holds everything up to the last converged step."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


@dataclass
class IndentationProblem:
    """The assembled pieces: body, constraints, adhesion term, solver, indenter geometry
    (:func:`indentation_problem` for the homogeneous block, :mod:`fem.pulloff` for the wrinkled
    bilayer); ``modulus`` is the shear modulus setting the default force scale of the depth
    steps (the block's G, the substrate's for a bilayer)."""

    solid: Solid
    constraints: Constraints
    adhesion: CylinderAdhesion
    solver: NewtonSolver
    x_axis: float
    symmetry_factor: float           # 2 for the half model, 1 for the full one
    contact_zone: float
    initial_gap: float
    R: float
    modulus: float


def default_newton_options():
    """Newton settings of a regular depth step: tight equilibrium (|R| <= 1e-9 of the force
    scale), few iterations (a regular step needs 2-10; more means the branch has ended), one
    Levenberg-Marquardt shift at most (an indefinite tangent also means the branch has ended:
    past a fold each shift is a factorisation, and a failing step should be cheap), no cuts
    inside the solver (the depth stepping of :func:`indent` cuts instead). A snap
    (:class:`SnapThrough`) allows ``snap.max_shifts``.

    SuperLU's minimum-degree ordering of A^T + A, not the geometric nested dissection: these
    meshes put most unknowns in a few fine rows under the indenter, and the dissection, cutting
    the bounding box across its longer (vertical) side at the unknowns' median height, cuts
    along those rows (R = 4000: the median is 2.5 below the surface, the first separator a whole
    fine row of 1,000 unknowns, and the next cuts go down row by row). Entries of the
    factors of the first tangent (paper domain 1000 x 800 unless named, default mesh), nested
    dissection against minimum degree: R = 20 on 46 x 24 3.0e5 / 3.4e4; R = 50 on 100 x 50
    7.0e5 / 9.4e4; R = 200 1.1e6 / 4.8e5; R = 400 1.8e6 / 6.3e5; R = 4000 (fine zone over the
    whole top, 13,885 unknowns) 1.5e8 / 1.4e6, one factorisation 228 s against 0.14 s.

    A run whose |R| has not come below its lowest for 5 iterations fails (``patience``): near the
    end of a branch |R| falls to just above the target in one or two iterations and then creeps
    up. Measured on the paper-size cell (h = 4, strain 0.1, eps 0.1, travel 3; flat and wrinkled
    paths): 16 of 121 Newton runs failed, all after the full 12 iterations, and 13 of them had
    their lowest |R| by iteration 2, while 55 of 58 converged runs lowered |R| at every
    iteration. With patience 5: the same pull-off force to 16 digits, 375 instead of 468
    iterations and 530 instead of 695 factorisations (one run that would have converged at
    iteration 11 fails and its step is halved). On the whole default point (travel 12, compression
    cached) no gain shows: wrinkled path 859 s against 836 s, each beside another job, with other
    snaps on the way (pull-off 10.952 against 10.999, normalized 0.5279 against 0.5302).

    A run also fails after two shifted iterations in a row that each left |R| above 0.9 of the
    one before (``shift_stagnation``): most failed runs of a wrinkled path creep like that, with
    the Levenberg-Marquardt shift at every iteration and |R| ratios of 0.95 to 1.2 (past the end
    of a branch, the tangent indefinite at every iterate). Replayed on the logged Newton runs of
    the whole default point's wrinkled path (by a session's script, not in the repository, on the
    runs logged by the one named in :class:`_StartChoice`): with the tangent start
    kept first, 63 of 262 runs failed and held 929 of 2,000 factorisations, and the rule would
    have ended them 371 factorisations sooner; with the secant start first (:class:`_StartChoice`),
    48 of 213 runs failed, with 645 of 925 factorisations, 312 sooner. In neither did it end a run
    that converged (patience 3, for comparison: 8 and 15 of them)."""
    return NewtonOptions(rtol=1e-9, max_iterations=12, max_shifts=1, max_cuts=0, dt_initial=np.inf,
                         dt_max=np.inf, ordering="MMD_AT_PLUS_A", patience=5, shift_stagnation=2)


def indentation_problem(G, lam, R, law, L=1000.0, H=800.0, *, initial_gap=6.0, symmetric=True,
                        mesh: IndentationMesh | None = None, formulation="mixed", degree=2,
                        newton_options: NewtonOptions | None = None, gap_function=None):
    """Build the discretised indentation problem (see the module docstring). ``formulation``,
    ``degree``: of the block's :class:`~fem.solid.Solid` (P1 is displacement-only)."""
    mesh = mesh or IndentationMesh()
    for name, value in (("G", G), ("lam", lam), ("R", R), ("L", L), ("H", H), ("initial_gap", initial_gap)):
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    zone = mesh.default_contact_zone(R) if mesh.contact_zone is None else float(mesh.contact_zone)
    width = 0.5 * L if symmetric else float(L)
    x_axis = 0.0 if symmetric else 0.5 * L
    zone = min(zone, width if symmetric else 0.5 * L)
    contact = (0.0, zone) if symmetric else (x_axis - zone, x_axis + zone)
    surface_size = min(mesh.surface_size, width, H)
    contact_size = min(mesh.contact_size, surface_size)
    bulk_size = H / 8 if mesh.bulk_size is None else mesh.bulk_size
    body = graded_rectangle(width, H, surface_size=surface_size, contact_zone=contact,
                            contact_size=contact_size, growth=mesh.growth,
                            bulk_size=max(bulk_size, surface_size))
    solid = Solid(body, NeoHookean(G, lam), formulation=formulation, degree=degree)
    c = Constraints(solid.n_u)
    bottom = solid.boundary_nodes("bottom")
    sides = np.setdiff1d(np.concatenate([solid.boundary_nodes("left"), solid.boundary_nodes("right")]), bottom)
    c.fix(solid.node_dofs(bottom), 0.0)
    c.fix(solid.node_dofs(sides, 0), 0.0)          # sides held in x; on the axis this is the mirror condition
    top_of_indenter = H + initial_gap + R

    def center(depth):
        return np.array([x_axis, top_of_indenter - depth])

    adhesion = CylinderAdhesion(solid, law, R, center, n_quadrature=mesh.n_quadrature,
                                gap_function=gap_function)
    options = newton_options or default_newton_options()
    solver = NewtonSolver(solid, c, terms=[adhesion], options=options)
    return IndentationProblem(solid, c, adhesion, solver, x_axis, 2.0 if symmetric else 1.0, zone,
                              float(initial_gap), float(R), float(G))


@dataclass
class _Step:
    depth: float
    force: float
    adhesion_energy: float
    min_gap: float
    phase: str
    jump: bool
    snap: bool
    newton_iterations: int
    min_J: float
    unstable_directions: int | None
    contact_radius: float | None
    contact_segments: int
    surface: dict = field(repr=False)


class _StartChoice:
    """Which start a depth step's Newton run tries first (:meth:`_Advance.regular`).

    The secant start, unless it has just failed where the tangent one converged: then the
    tangent start goes first for the next 1, 2, 4, ... (at most :attr:`MAX_BACKOFF`) converged
    runs, doubling each time the secant fails again at the step that tries it again, and back
    to 1 when it converges. Such a step tries the tangent start too before it is rejected, so a
    try costs one Newton run. Keeping the tangent first after one failure cost 3x: paper-size
    cell (h = 4, strain 0.1, eps 0.1, travel 12), wrinkled path run alone from the cached cell at
    f6514bb by a session's script that logged every Newton run (not in the repository; the
    path's iteration counts are also in a run record's ``size.wrinkled``, from ``fem-vs-lattice
    run pulloff --solver fem``): 226 of 253 Newton runs from the tangent, 1,021
    iterations in accepted steps, 2,118 factorisations, 771 s; the secant first at every step:
    187 of 204 runs from the secant, 335 iterations, 1,030 factorisations, 374 s (pull-off
    10.978 against 10.952: the snaps are located at other depths)."""

    MAX_BACKOFF = 64

    def __init__(self, tangent_steps=0, backoff=1):
        self.tangent_steps = tangent_steps    # converged runs left that try the tangent first
        self.backoff = backoff                # the next such run of steps, should the secant fail

    def order(self):
        return ["tangent", "secant"] if self.tangent_steps > 0 else ["secant", "tangent"]

    def retrying_secant(self):
        """The secant goes first again after failing (the step tries both starts)."""
        return self.tangent_steps == 0 and self.backoff > 1

    def converged(self, start, second):
        """``start`` converged, as the ``second`` start tried (the other one failed)."""
        if start == "secant":
            self.tangent_steps, self.backoff = 0, 1
        elif second:
            self.tangent_steps, self.backoff = self.backoff, min(2 * self.backoff, self.MAX_BACKOFF)
        else:
            self.tangent_steps = max(0, self.tangent_steps - 1)


class _Advance:
    """Equilibrium at a new depth from a converged state: a regular Newton step (tangent
    predictor), or, if allowed, a snap to another branch (:class:`SnapThrough`)."""

    def __init__(self, solver: NewtonSolver, term: CylinderAdhesion, snap: SnapThrough):
        self.solver, self.term, self.snap = solver, term, snap
        self.choice = _StartChoice()

    def regular(self, state, depth, previous=None, thorough=True):
        """Newton at ``depth`` from one of two starts, in the order of :attr:`choice`
        (:class:`_StartChoice`), the other if the first fails:

        - the secant extrapolation along the branch (needs ``previous``, the state before
          ``state`` on the same branch): it carries the contact zone along with the indenter, so
          the contact points do not start deep inside the repulsive wall (as they do from the
          old configuration); that halves the iterations per unit depth of a JKR indentation.
        - the tangent predictor: where the branch bends sharply (a neighbouring crest drawn up
          before it snaps in) the secant start fails and this one converges. On the retraction
          of the paper's Sec. 5.1 cell (6 contact segments, depth 5.44) the secant start failed
          at steps of 0.02 and 0.04 (|R| still 1e6 after 12 iterations) where the tangent one
          converged in 8 iterations; with the secant start always first, that retraction ran
          at the smallest step.

        ``thorough=False`` (a step the caller can still halve): the first start only, so that a
        step too long or across the end of a branch fails after one Newton run (both where the
        secant start is tried again after failing).
        ``thorough=True`` (the smallest step, before a snap is tried): both starts. Both with
        the solver's Levenberg-Marquardt shifts: at the peeling edges of the Sec. 5.1 cell the
        tangent is indefinite, and without a shift the secant start failed at its first
        iteration for steps of 0.025 that converged in 2 iterations with one."""
        starts, choice = ["tangent"], previous is not None and previous.t != state.t
        if choice:
            starts = self.choice.order()
            if not (thorough or self.choice.retrying_secant()):
                starts = starts[:1]
        for k, start in enumerate(starts):
            try:
                out = self._secant(state, depth, previous) if start == "secant" else self._tangent(state, depth)
                out = self._stable(*out)
            except SolverFailed:
                if k == len(starts) - 1:
                    raise
                continue
            if choice:
                self.choice.converged(start, second=k == 1)
            return out

    def _stable(self, state, iterations, min_J, unstable):
        """The run's result if its equilibrium is stable; SolverFailed if it is a saddle. A start
        can converge onto the unstable branch between two stable ones: on the slow test's 4-wave
        cell (h = 2, R = 200), the secant start at retraction depth 2.2758, as a crest let go,
        converged (its last iteration shifted, so with no inertia count) to a state with one
        negative direction, and the crest's snap was spread over three smallest steps, the last
        one marked as a jump of 0.19. The count is taken afresh where the run's last
        factorisation gave none (a shifted or a zero-iteration run)."""
        if unstable is None:
            unstable = self.solver.unstable_directions(state)
        if unstable:
            raise SolverFailed(f"converged to an unstable equilibrium ({unstable} negative Hessian "
                               f"eigenvalues) at depth {state.t:.6g}", state, state.t, [])
        return state, iterations, min_J, unstable

    def _secant(self, state, depth, previous):
        r = (depth - state.t) / (state.t - previous.t)
        start = State(depth, state.u + r * (state.u - previous.u), state.p + r * (state.p - previous.p))
        rec = StepRecord(state.t, depth, False)
        new = self.solver.equilibrate(start, record=rec)
        return new, rec.iterations, rec.min_J, rec.unstable_directions

    def _tangent(self, state, depth):
        sol = self.solver.solve(t_end=depth, state=state, dt=abs(depth - state.t))
        recs = sol.accepted_steps
        return (sol.state, sum(r.iterations for r in recs), min(r.min_J for r in recs),
                recs[-1].unstable_directions)

    def snap_through(self, state, depth):
        """Energy descent from ``state``'s configuration with the indenter at ``depth``: rounds of
        convexified-tangent descent (loose tolerance, tightened by 10 each round) and exact
        Newton polish, each round restarting from the last iterate of the one before."""
        o, term, snap = self.solver.options, self.term, self.snap
        saved = (o.rtol, o.max_iterations, term.tangent, term.negative_curvature_kept, o.max_shifts,
                 o.expansions, o.patience, o.shift_stagnation)
        o.max_shifts = max(o.max_shifts, snap.max_shifts)
        o.expansions = snap.expansions
        o.patience = o.shift_stagnation = 0   # a snap is one long descent: |R| may rise for many iterations
        current, iterations, error = state, 0, None
        try:
            for round_ in range(snap.rounds):
                o.rtol, o.max_iterations = snap.rtol * 0.1**round_, snap.max_iterations
                term.tangent, term.negative_curvature_kept = "convex", snap.negative_curvature_kept
                rec = StepRecord(state.t, depth, False)
                try:
                    current = self.solver.equilibrate(current, depth, record=rec)
                except SolverFailed as exc:
                    current, error = self._last_iterate(depth, current), exc
                iterations += rec.iterations
                o.rtol, o.max_iterations, term.tangent = saved[0], max(saved[1], 40), "exact"
                rec = StepRecord(depth, depth, False)
                try:
                    new = self.solver.equilibrate(current, depth, record=rec)
                    return new, iterations + rec.iterations, rec.min_J, rec.unstable_directions
                except SolverFailed as exc:
                    current, error = self._last_iterate(depth, current), exc
                    iterations += rec.iterations
        finally:
            (o.rtol, o.max_iterations, term.tangent, term.negative_curvature_kept, o.max_shifts, o.expansions,
             o.patience, o.shift_stagnation) = saved
        raise SolverFailed(f"snap not converged in {snap.rounds} rounds ({iterations} iterations): {error}",
                           state, state.t, [])

    def _last_iterate(self, depth, fallback):
        """The last iterate of a Newton run that did not converge (the adhesion term saw it)."""
        u = self.term.last_u
        if u is None:
            return fallback
        try:
            return self.solver.state_from(self.solver.constraints.restrict(u), depth)
        except Exception:
            return fallback


def indent(G, lam, R, law, L=1000.0, H=800.0, *, initial_gap=6.0, max_depth=12.0, max_force=None,
           retract_to=None, symmetric=True, mesh: IndentationMesh | None = None,
           steps: DepthSteps | None = None, snap: SnapThrough | None = None, formulation="mixed",
           degree=2, newton_options: NewtonOptions | None = None, contact_half_width: Callable | None = None,
           contact_edge_gap=None, gap_function=None, progress: Callable[[dict], None] | None = None, vtu_dir=None,
           keep_surfaces=True):
    """Indent the homogeneous block to ``max_depth`` (or until the force reaches ``max_force``),
    then retract until the indenter has pulled off (a jump on retraction after which |P| is
    below 5 % of the most tensile force; or the indenter is back at its starting gap), or down
    to depth ``retract_to`` if given.

    ``law``: adhesion law object (``evaluate(g)`` or ``energy/traction/stiffness``; ``gamma``
    and ``rc`` are used when present). ``contact_half_width(x, gap, contact_edge_gap, x_axis)``:
    the contact definition to report with (optional; ``contact_edge_gap`` is its threshold gap).
    ``gap_function``: see :class:`fem.adhesion_term.CylinderAdhesion`. ``progress(dict)`` is
    called after every accepted step. ``vtu_dir``: VTU snapshots at the start, before and after
    every jump, at the deepest point and at the pull-off force.

    Returns the dict of :func:`follow_indentation`, with ``parameters`` (the arguments).
    Raises :class:`IndentationFailed` (with the partial result) if a depth cannot be reached.
    """
    tic = time.perf_counter()
    steps, snap = steps or DepthSteps(), snap or SnapThrough()
    path_tolerances(steps, law, G, R, max_depth)           # bad input fails before the mesh is built
    problem = indentation_problem(G, lam, R, law, L, H, initial_gap=initial_gap, symmetric=symmetric,
                                  mesh=mesh, formulation=formulation, degree=degree,
                                  newton_options=newton_options,
                                  gap_function=gap_function)
    parameters = dict(G=G, lam=lam, R=R, L=L, H=H, initial_gap=initial_gap, max_depth=max_depth,
                      max_force=max_force, retract_to=retract_to, symmetric=symmetric,
                      formulation=formulation, degree=degree, mesh=asdict(mesh or IndentationMesh()))
    start = problem.solver.equilibrate(problem.solver.initial_state(0.0))
    return follow_indentation(problem, law, start, max_depth=max_depth, max_force=max_force,
                              retract_to=retract_to, steps=steps, snap=snap,
                              contact_half_width=contact_half_width, contact_edge_gap=contact_edge_gap,
                              progress=progress, vtu_dir=vtu_dir, keep_surfaces=keep_surfaces,
                              parameters=parameters, tic=tic)


def path_tolerances(steps: DepthSteps, law, modulus, R, max_depth):
    """Checked step settings with their defaults resolved: dict ``max_force_change``,
    ``max_energy_change``, ``jump_force``, ``gamma`` (``modulus``: the shear modulus that sets
    the force scale (G gamma^2 R)^(1/3), the substrate's for a bilayer)."""
    if not (0 < steps.min <= steps.initial <= steps.max):
        raise ValueError(f"need 0 < min <= initial <= max for the depth steps, got {steps!r}")
    if not (np.isfinite(max_depth) and max_depth > 0):
        raise ValueError(f"max_depth must be a positive finite number, got {max_depth!r}")
    gamma = float(getattr(law, "gamma", np.nan))
    has_gamma = np.isfinite(gamma) and gamma > 0
    force_scale = (modulus * gamma**2 * R) ** (1.0 / 3.0) if has_gamma else 1.0
    dP_max = steps.max_force_change if steps.max_force_change is not None else 0.2 * force_scale
    dE_max = (steps.max_energy_change if steps.max_energy_change is not None
              else (4.0 * gamma if has_gamma else np.inf))
    jump_force = steps.jump_force if steps.jump_force is not None else dP_max
    return dict(max_force_change=dP_max, max_energy_change=dE_max, jump_force=jump_force, gamma=gamma)


def follow_indentation(problem: IndentationProblem, law, start: State, *, max_depth, max_force=None,
                       retract_to=None, steps: DepthSteps | None = None, snap: SnapThrough | None = None,
                       contact_half_width: Callable | None = None, contact_edge_gap=None,
                       progress: Callable[[dict], None] | None = None, vtu_dir=None, keep_surfaces=True,
                       parameters=None, tic=None, checkpoint=None, checkpoint_every=300.0):
    """The indentation path of any :class:`IndentationProblem` (the homogeneous block of
    :func:`indent`, the wrinkled bilayer of :mod:`fem.pulloff`) from the equilibrium ``start``
    (load parameter = depth): approach to ``max_depth`` / ``max_force``, then retraction past
    pull-off (or to ``retract_to``), with the adaptive depth steps, snaps and jump marking of the
    module docstring. ``parameters`` (dict) is returned with the resolved step settings added;
    ``tic`` is the wall-clock start to count from (default: now).

    ``checkpoint`` (a file name): the path so far is saved there (pickle, written atomically)
    every ``checkpoint_every`` seconds of wall time and at the end of the approach, and removed
    when the path is complete; if the file exists at the start, the path resumes from it. The
    caller keys the name by everything that decides the path; a file whose step settings,
    unknowns or start state differ from this call's is refused (ValueError). ``wall_time_s``
    and ``timings`` of a resumed path add up its runs; ``resumed`` lists where each run resumed.

    Returns a dict: ``curve`` (lists per accepted step: ``depth``, ``force``,
    ``adhesion_energy``, ``min_gap``, ``contact_radius`` (None without a definition), ``phase``
    ('approach'/'retraction'), ``jump``, ``snap``, ``newton_iterations``, ``min_J``,
    ``unstable_directions``), ``surfaces`` (per step: surface node reference ``X``, current
    ``x``, ``y`` and ``gap``, sorted along X), ``jumps`` (phase, depth before/after, force and
    adhesion energy before/after), ``pull_off_force`` (magnitude of the most tensile force on
    retraction), ``pull_off_depth``, ``pull_off_contact_radius``, ``pull_in_depth`` and
    ``pull_in_force`` (last state before the approach jump), ``approach_min_force``,
    ``max_force``, ``max_contact_radius``, ``refined_zone_exceeded``, ``x_axis``, ``min_J``,
    ``unstable_steps``, ``mesh`` (n_elements, n_unknowns, contact_zone, min_surface_facet),
    ``accepted_steps``, ``rejected_steps``, ``newton_iterations_total``, ``timings``,
    ``snapshots``, ``wall_time_s``, ``complete``, ``message``, ``parameters``, ``resumed``.
    Raises :class:`IndentationFailed` (with the partial result) if a depth cannot be reached.
    """
    tic = time.perf_counter() if tic is None else tic
    steps = steps or DepthSteps()
    snap = snap or SnapThrough()
    tol = path_tolerances(steps, law, problem.modulus, problem.R, max_depth)
    dP_max, dE_max, jump_force = tol["max_force_change"], tol["max_energy_change"], tol["jump_force"]
    solid, solver, term, k = problem.solid, problem.solver, problem.adhesion, problem.symmetry_factor
    advance = _Advance(solver, term, snap)
    if contact_half_width is not None and contact_edge_gap is None:
        raise ValueError("contact_half_width needs its threshold: pass contact_edge_gap")
    vtu_dir = Path(vtu_dir) if vtu_dir is not None else None
    if vtu_dir is not None:
        vtu_dir.mkdir(parents=True, exist_ok=True)
    snapshots = []

    def snapshot(name, state):
        if vtu_dir is not None:
            path = vtu_dir / f"{len(snapshots):02d}-{name}-depth{state.t:+.3f}.vtu"
            write_vtu(path, solid, state.u, state.p)
            snapshots.append(str(path))

    def measure(state, phase, iterations, min_J, unstable, snapped):
        surf = term.surface(state.u, state.t)
        a = None
        if contact_half_width is not None:
            a = float(contact_half_width(surf["x"][:, 0], surf["gap"], contact_edge_gap, problem.x_axis))
        segments = _count_runs(surf["gap"] < contact_edge_gap) if contact_edge_gap is not None else 1
        return _Step(depth=float(state.t), force=k * float(term.indenter_force(state.u, state.t)[1]),
                     adhesion_energy=k * term.energy(state.u, state.t), min_gap=float(surf["gap"].min()),
                     phase=phase, jump=False, snap=snapped, newton_iterations=int(iterations),
                     min_J=float(min_J), unstable_directions=unstable, contact_radius=a,
                     contact_segments=segments,
                     surface={"X": surf["X"], "x": surf["x"][:, 0], "y": surf["x"][:, 1], "gap": surf["gap"]})

    parameters = {**(parameters or {}), "max_depth": max_depth, "max_force": max_force,
                  "retract_to": retract_to, "steps": asdict(steps), "snap": asdict(snap), **tol}
    state = start
    history = [measure(state, "approach", 0, solid.min_jacobian(state.u), None, False)]
    snapshot("start", state)
    jumps, rejected = [], [0]
    best_pull_off = None          # (force, state): most tensile on retraction
    h = steps.initial
    reach = math.inf              # the longest step expected to converge (NEWTON_REACH_GROWTH)
    previous = None               # the state before `state` on the same branch (secant predictor)
    refined = False               # the pull-off force minimum has been refined
    first_phase, resumed = 0, []
    saved = _read_checkpoint(checkpoint, parameters, solver, start)
    if saved is not None:
        history, jumps, rejected = saved["history"], saved["jumps"], [saved["rejected"]]
        best_pull_off, h, previous, state = saved["best_pull_off"], saved["h"], saved["previous"], saved["state"]
        reach = saved.get("reach", math.inf)
        refined, first_phase = saved["refined"], saved["phase_index"]
        advance.choice = _StartChoice(**saved.get("start_choice", {}))   # absent in files of before it was kept
        snapshots[:] = saved["snapshots"]
        resumed = saved["resumed"] + [dict(phase=history[-1].phase, depth=history[-1].depth,
                                           wall_time_s=saved["wall_time_s"])]
        tic -= saved["wall_time_s"]
        for name, seconds in saved["timings"].items():
            solver.timings[name] += seconds
    last_save = [time.perf_counter()]

    def save(phase_index):
        write_pickle(checkpoint, dict(
            parameters=parameters, n_unknowns=solver.n_unknowns, start_u=start.u, phase_index=phase_index,
            history=history, jumps=jumps, rejected=rejected[0], best_pull_off=best_pull_off, h=h,
            previous=previous, state=state, refined=refined, snapshots=snapshots, resumed=resumed,
            start_choice=vars(advance.choice), reach=reach,
            wall_time_s=time.perf_counter() - tic, timings=dict(solver.timings)))
        last_save[0] = time.perf_counter()

    def result(complete, message=""):
        out = _result(history, jumps, problem, solver, tic, rejected[0], snapshots, complete,
                      message, keep_surfaces, parameters)
        return dict(out, resumed=resumed)

    for phase_index, (phase, direction) in enumerate((("approach", 1.0), ("retraction", -1.0))):
        if phase_index < first_phase:
            continue
        while True:
            last = history[-1]
            if phase == "approach":
                if last.depth >= max_depth - 1e-12 or (max_force is not None and last.force >= max_force):
                    break
                target = max_depth
            else:
                if retract_to is not None and last.depth <= retract_to + 1e-12:
                    break
                if retract_to is None and (_detached(history) or last.min_gap >= history[0].min_gap):
                    break          # pulled off, or back at the starting gap without a contact
                target = retract_to if retract_to is not None else -np.inf
            if len(history) > steps.max_steps:
                raise IndentationFailed(f"more than {steps.max_steps} depth steps", result(False, "max_steps"))
            h_try = min(h, abs(target - last.depth))
            d1 = last.depth + direction * h_try
            at_min = h_try <= steps.min * (1 + 1e-9) or not steps.adaptive
            snapped = False
            try:
                # a step that can still be halved fails fast; the smallest one tries hard, since
                # its failure means the branch has ended
                new_state, iters, min_J, unstable = advance.regular(state, d1, previous, thorough=at_min)
            except SolverFailed as exc:
                if not at_min:
                    rejected[0] += 1
                    h = max(0.5 * h_try, steps.min)
                    reach = h
                    continue
                # the branch has ended between last.depth and d1: snap to another one
                try:
                    new_state, iters, min_J, unstable = advance.snap_through(state, d1)
                    snapped = True
                except SolverFailed as exc2:
                    raise IndentationFailed(
                        f"{phase}: no equilibrium at depth {d1:.6g} from depth {last.depth:.6g}: the "
                        f"regular step failed ({exc}) and so did the snap to another branch ({exc2})",
                        result(False, str(exc2))) from None
            step = measure(new_state, phase, iters, min_J, unstable, snapped)
            segments = max(1, min(step.contact_segments, last.contact_segments))
            change = max(abs(step.force - last.force) / dP_max,
                         abs(step.adhesion_energy - last.adhesion_energy) / (dE_max * segments),
                         abs(step.min_gap - last.min_gap) / steps.max_gap_change)
            # a contact segment that appears or goes (a wrinkle snaps in or lets go) is located to
            # the smallest step, however small the change it makes among many others
            regrouped = step.contact_segments != last.contact_segments
            if steps.adaptive and (change > 1.0 or regrouped) and not at_min:
                rejected[0] += 1
                h = max(h_try * max(0.125, min(0.5, 0.7 / max(change, 1.0))), steps.min)
                continue
            # a jump: the force leaves the branch's trend (linear extrapolation from the last two
            # steps on it; the plain change after a jump) at the smallest step, or a snap
            trend = last.force
            if previous is not None and len(history) >= 2 and history[-2].depth != last.depth:
                trend += (last.force - history[-2].force) * (step.depth - last.depth) / (last.depth - history[-2].depth)
            step.jump = abs(step.force - trend) > jump_force and (at_min or snapped)
            if step.jump:
                jumps.append(dict(phase=phase, depth=step.depth, depth_before=last.depth,
                                  force_before=last.force, force_after=step.force,
                                  adhesion_energy_before=last.adhesion_energy,
                                  adhesion_energy_after=step.adhesion_energy,
                                  newton_iterations=step.newton_iterations, snap=snapped))
                snapshot(f"{phase}-before-jump", state)
                snapshot(f"{phase}-after-jump", new_state)
            history.append(step)
            if (phase == "retraction" and not refined and not step.jump and previous is not None
                    and len(history) >= 3 and history[-3].phase == "retraction"
                    and history[-2].force < min(history[-3].force, step.force)):
                # the force minimum (pull-off force) is bracketed: one more state at the vertex
                # of the parabola through the three last points, inserted where it belongs
                refined = True
                extra = _refine_minimum(advance, history[-3:], (previous, state, new_state), measure)
                if extra is not None:
                    history.insert(len(history) - (1 if extra[0].depth < history[-2].depth else 2), extra[0])
                    if best_pull_off is None or extra[0].force < best_pull_off[0]:
                        best_pull_off = (extra[0].force, extra[1])
            previous, state = (None if step.jump else state), new_state
            if phase == "retraction" and (best_pull_off is None or step.force < best_pull_off[0]):
                best_pull_off = (step.force, state)
            if progress is not None:
                progress(dict(phase=phase, depth=step.depth, force=step.force,
                              contact_radius=step.contact_radius, min_gap=step.min_gap, jump=step.jump,
                              snap=snapped, step=h_try, newton_iterations=iters,
                              wall_time_s=time.perf_counter() - tic))
            if steps.adaptive:
                # the change grows about linearly with the step: aim at 70 % of the tolerance
                h = float(np.clip(h_try * 0.7 / max(change, 1e-6), 0.5 * h_try, steps.grow * h_try))
                reach *= NEWTON_REACH_GROWTH
                h = min(max(min(h, reach), steps.min), steps.max)
            if checkpoint is not None and time.perf_counter() - last_save[0] >= checkpoint_every:
                save(phase_index)
        if phase == "approach":
            snapshot("deepest", state)
            h, reach = steps.initial, math.inf
            if checkpoint is not None:
                save(phase_index + 1)
    if best_pull_off is not None:
        snapshot("pull-off", best_pull_off[1])
    out = result(True)
    if checkpoint is not None and Path(checkpoint).exists():
        Path(checkpoint).unlink()
    return out


def _count_runs(mask):
    """Number of maximal runs of True in a boolean sequence."""
    mask = np.asarray(mask, dtype=bool)
    return int(mask[0]) + int(np.count_nonzero(mask[1:] & ~mask[:-1])) if mask.size else 0


def _read_checkpoint(checkpoint, parameters, solver, start):
    """The saved path of :func:`follow_indentation` if ``checkpoint`` names a file, after
    checking that it belongs to this call; None if there is none."""
    if checkpoint is None or not Path(checkpoint).exists():
        return None
    saved = read_pickle(checkpoint)
    scale = max(float(np.abs(start.u).max()), 1.0)

    def text(settings):            # compared as text: NaN == NaN (gamma of a law without one)
        return json.dumps(settings, sort_keys=True, default=repr)

    if text(saved["parameters"]) != text(parameters) or saved["n_unknowns"] != solver.n_unknowns:
        raise ValueError(f"checkpoint {checkpoint} is of another path (its step settings or unknowns "
                         f"differ from this call's): delete it or pass another file")
    if saved["start_u"].shape != start.u.shape or np.abs(saved["start_u"] - start.u).max() > 1e-8 * scale:
        raise ValueError(f"checkpoint {checkpoint} starts from another state than this call: delete it "
                         f"or pass another file")
    return saved


def _refine_minimum(advance, steps3, states3, measure):
    """(step, state) at the vertex of the parabola P(d) through three steps whose middle one
    has the lowest force, solved from the nearest of them, by halves if the whole step fails
    (the steps there are long: the force hardly changes); None if that fails."""
    d = np.array([s.depth for s in steps3])
    P = np.array([s.force for s in steps3])
    c2, c1, _ = np.polyfit(d, P, 2)
    if c2 <= 0:
        return None
    vertex = -c1 / (2 * c2)
    if not (min(d) < vertex < max(d)) or np.min(np.abs(d - vertex)) < 1e-3 * np.ptp(d):
        return None
    start, spent = states3[int(np.argmin(np.abs(d - vertex)))], 0
    for _ in range(4):
        try:
            state, iters, min_J, unstable = advance.regular(start, vertex)
            return measure(state, "retraction", spent + iters, min_J, unstable, False), state
        except SolverFailed:
            pass
        try:
            start, iters, _, _ = advance.regular(start, 0.5 * (start.t + vertex))
            spent += iters
        except SolverFailed:
            return None
    return None


def _detached(history):
    """Pulled off: a jump on retraction, after which |P| is below 5 % of the most tensile force
    and the adhesion energy below 5 % of its largest magnitude along the path. The energy test
    is there for a wrinkled surface: after one wrinkle lets go, the force of the wrinkles still
    attached can pass through zero on its way to tension (paper size, strain 0.075, eps 0.1:
    P = 0.06 after the jump from 5 to 3 wrinkles in contact, the adhesion energy still 56 % of
    its largest; after a true pull-off it is at most 0.5 % in every paper-size run)."""
    retraction = [s for s in history if s.phase == "retraction"]
    if not any(s.jump for s in retraction):
        return False
    most_tensile = min(s.force for s in retraction)
    largest_energy = max(abs(s.adhesion_energy) for s in history)
    return (abs(retraction[-1].force) < 0.05 * abs(most_tensile)
            and abs(retraction[-1].adhesion_energy) < 0.05 * largest_energy)


def _result(history, jumps, problem, solver, tic, rejected, snapshots, complete, message,
            keep_surfaces, parameters):
    curve = {name: [getattr(s, name) for s in history]
             for name in ("depth", "force", "adhesion_energy", "min_gap", "contact_radius", "phase",
                          "jump", "snap", "newton_iterations", "min_J", "unstable_directions")}
    out = {"curve": curve, "jumps": jumps, "complete": complete, "message": message}
    retraction = [s for s in history if s.phase == "retraction"]
    approach = [s for s in history if s.phase == "approach"]
    if retraction:
        po = min(retraction, key=lambda s: s.force)
        out.update(pull_off_force=max(-po.force, 0.0), pull_off_depth=po.depth,
                   pull_off_contact_radius=po.contact_radius)
    else:
        out.update(pull_off_force=None, pull_off_depth=None, pull_off_contact_radius=None)
    approach_jumps = [j for j in jumps if j["phase"] == "approach"]
    out["pull_in_depth"] = approach_jumps[0]["depth_before"] if approach_jumps else None
    out["pull_in_force"] = approach_jumps[0]["force_before"] if approach_jumps else None
    out["approach_min_force"] = min(s.force for s in approach)
    out["max_force"] = max(s.force for s in history)
    radii = [s.contact_radius for s in history if s.contact_radius is not None]
    out["max_contact_radius"] = max(radii) if radii else None
    out["refined_zone_exceeded"] = bool(radii) and max(radii) > problem.contact_zone / 1.5
    if keep_surfaces:
        out["surfaces"] = [s.surface for s in history]
    out["x_axis"] = problem.x_axis
    out["min_J"] = min(s.min_J for s in history)
    out["unstable_steps"] = sum(1 for s in history if s.unstable_directions)
    out["mesh"] = dict(n_elements=problem.solid.body.n_elements, n_unknowns=solver.n_unknowns,
                       contact_zone=problem.contact_zone,
                       min_surface_facet=float(problem.adhesion.weights.sum(axis=1).min()))
    out["rejected_steps"] = rejected
    out["accepted_steps"] = len(history) - 1
    out["newton_iterations_total"] = int(sum(s.newton_iterations for s in history))
    out["timings"] = dict(solver.timings)
    out["snapshots"] = snapshots
    out["wall_time_s"] = time.perf_counter() - tic
    out["parameters"] = parameters
    return out
