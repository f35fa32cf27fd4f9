"""The FEM behind the path interface: a `fem.indent.IndentationProblem` (the homogeneous JKR
block of `fem.indent.indentation_problem` or the wrinkled bilayer of `fem.pulloff`) with the
load parameter = indenter depth.

Corrector and descent are the body's energy-descent Newton (`fem.newton.NewtonSolver`) with two
fixed option sets, passed per call: the problem's own (`fem.indent.default_newton_options`,
`fem.pulloff.newton_options`: a regular run that fails fast where the step is too long or
crosses the end of the branch, so that the driver halves it) and :func:`descent_options`.
The predictor is the driver's extrapolation with one rule at the indenter's wall
(:func:`~fem_vs_lattice.paths.equilibrium.keep_out_of_wall`): surface nodes it would put inside
the law's zero-traction gap are moved onto it and the rest of the body follows by the last
factorised tangent (`fem.newton.NewtonSolver.follow_moves`), so that the move distorts no element.
Stability is the inertia of the last factorisation of the run (at its last-but-one iterate,
which the quadratic convergence puts within round-off of the equilibrium); where the run's
last iteration was shifted (no inertia from it) it is counted afresh.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from fem.export import write_vtu
from fem.indent import IndentationProblem
from fem.newton import NewtonOptions, SolverFailed, State, StepRecord

from fem_vs_lattice.paths.equilibrium import Equilibrium, NotConverged, extrapolation_weights, keep_out_of_wall
from fem_vs_lattice.paths.measures import count_runs

__all__ = ["FemIndentation", "descent_options"]


def descent_options(corrector: NewtonOptions):
    """The descent onto another branch after a snap: the corrector's energy-descent Newton with
    up to 8 Levenberg-Marquardt shifts (tending to scaled steepest descent where the tangent is
    indefinite) and up to 6 doublings of a full step while the energy keeps falling (a contact
    zipping shut or open moves far; the shifted model is too stiff for it), 1000 iterations: a
    contact zipping along the paper's cell closes about one surface element an iteration while
    the energy falls all the way, and a descent cut short loses the whole path, so the cap only
    bounds the cost (the preload map's points that stopped at 300,
    reports/data/pulloff-preload-fem-eps*-shallow.json, and their runs again, ``*-retry.json``).
    Every model is convex (``convex_models``: an unshifted tangent with a negative direction is
    shifted as well, the trust-region rule): the indefinite Newton step, a descent direction
    though it is, is drawn to the saddle that ends the branch, onto which the descent then
    converged, to be pushed off again, or on which it spent its iterations (case
    ``fem-pulloff-337x30`` of ``fem_vs_lattice.studies.benchmarks.paths``). A descent that
    converges onto a saddle all the same (a crest of a wrinkled surface between letting go and
    holding on) leaves it along its lowest mode and descends again (``on_unstable="perturb"``;
    a small push first, down the mode from a saddle it lands on again:
    `fem.newton.NewtonSolver._leave_unstable`):
    a snap of a wrinkled surface can pass a saddle for each crest that lets go or holds on on its
    way. Each switch lowers the energy, so the cap only bounds the cost: 50, two per crest of the
    paper's 25-wrinkle cell (three were too few for the four-wrinkle cell of
    ``tests/test_fem_pulloff.py``, twelve for the paper's cell at eps 0.5 under the published
    protocol, whose contact spans several crests)."""
    return replace(corrector, max_iterations=1000, max_shifts=8, expansions=6, on_unstable="perturb",
                   max_branch_switches=50, convex_models=True)


class FemIndentation:
    """:class:`~fem_vs_lattice.paths.equilibrium.PathSolver` of an indentation problem.

    ``contact_edge_gap``: surface points with a smaller gap are in contact; their runs are the
    contact segments (the equilibria's ``signature``). ``contact_half_width(x, gap, edge, x_axis)``
    (optional) adds ``contact_radius`` to the measures. ``keep_surfaces``: keep each
    equilibrium's surface (reference X, current x, y, gap) in its measures. The predictor puts no
    surface node that was outside the adhesion law's zero-traction gap (its ``equilibrium_gap``)
    inside it (:func:`~fem_vs_lattice.paths.equilibrium.keep_out_of_wall`; a law without one: no
    such rule)."""

    def __init__(self, problem: IndentationProblem, *, contact_edge_gap=None, contact_half_width=None,
                 corrector: NewtonOptions | None = None, descent: NewtonOptions | None = None,
                 keep_surfaces=True):
        self.problem = problem
        self.solver = problem.solver
        self.edge, self.half_width = contact_edge_gap, contact_half_width
        self.corrector = corrector or problem.solver.options
        self.descent = descent or descent_options(self.corrector)
        self.keep_surfaces = keep_surfaces
        self.wall_gap = getattr(problem.adhesion.law, "equilibrium_gap", None)
        self.extra_factorizations = 0
        self.wall_moves = 0

    def start(self):
        """The equilibrium at depth 0 (the indenter out of contact) from the reference state."""
        return self.equilibrate(0.0, self.solver.initial_state(0.0), descent=True)

    def equilibrate(self, load, guess, *, descent=False):
        rec = StepRecord(guess.t, load, False)
        try:
            state = self.solver.equilibrate(State(load, guess.u, guess.p), load, record=rec,
                                            options=self.descent if descent else self.corrector)
        except SolverFailed as exc:
            raise NotConverged(str(exc)) from None
        unstable = rec.unstable_directions
        if unstable is None:
            self.extra_factorizations += 1
            unstable = self.solver.unstable_directions(state)
        return self.measure(state, rec.iterations, unstable)

    def measure(self, state, iterations=0, unstable=None):
        """The :class:`Equilibrium` of a converged ``state``."""
        p, term, k = self.problem, self.problem.adhesion, self.problem.symmetry_factor
        surf = term.surface(state.u, state.t)
        segments = count_runs(surf["gap"] < self.edge) if self.edge is not None else None
        measures = dict(adhesion_energy=k * term.energy(state.u, state.t), min_gap=float(surf["gap"].min()),
                        contact_segments=segments, min_J=float(p.solid.min_jacobian(state.u)))
        if self.half_width is not None:
            measures["contact_radius"] = float(self.half_width(surf["x"][:, 0], surf["gap"], self.edge, p.x_axis))
        if self.keep_surfaces:
            measures["surface"] = {"X": surf["X"], "x": surf["x"][:, 0], "y": surf["x"][:, 1], "gap": surf["gap"]}
        return Equilibrium(load=float(state.t), state=state, energy=k * self.solver.total_energy(state),
                           force=k * float(term.indenter_force(state.u, state.t)[1]),
                           unstable_directions=unstable, iterations=iterations, measures=measures,
                           signature=segments)

    def predict(self, load, branch):
        w = extrapolation_weights([e.load for e in branch], load)
        u = sum(wi * e.state.u for wi, e in zip(w, branch))
        p = sum(wi * e.state.p for wi, e in zip(w, branch))
        if self.wall_gap is not None:
            term = self.problem.adhesion
            nodes, last = term.surface_nodes, branch[-1].state
            x = self.problem.solid.node_positions[nodes] + u.reshape(-1, 2)[nodes]
            gap, normal = term.gap_function(x, term.center(load), term.radius, hessian=False)
            moved_x, moved = keep_out_of_wall(x, gap, normal, term.surface(last.u, last.t)["gap"],
                                              self.wall_gap)
            if moved.any():
                dofs = (2 * nodes[moved, None] + np.arange(2)).ravel()
                u, p = self.solver.follow_moves(u, p, dofs, (moved_x - x)[moved].ravel())
                self.wall_moves += int(moved.sum())
        return State(load, u, p)

    def snapshot(self, folder):
        """A snapshot writer for :func:`fem_vs_lattice.paths.indentation.follow_indentation`:
        each headline state as ``NN-label-depth+D.vtu`` in ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = []

        def write(equilibrium, label):
            path = folder / f"{len(written):02d}-{label}-depth{equilibrium.load:+.3f}.vtu"
            write_vtu(path, self.problem.solid, equilibrium.state.u, equilibrium.state.p)
            written.append(str(path))
            return str(path)
        return write

    def counts(self):
        c = self.solver.counts
        return {"evaluations": c["assembly"], "factorizations": c["factorization"],
                "stability_factorizations": self.extra_factorizations, "wall_moves": self.wall_moves,
                **{f"seconds_{k}": v for k, v in self.solver.timings.items()}}
