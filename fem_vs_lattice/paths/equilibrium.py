"""The interface between the path driver and a solver, in the spirit of ASE's calculators.

A solver (the FEM body of `fem`, the LAMMPS lattice of `lattice`, a toy model in the tests) is
asked one thing: *the equilibrium at load ``load`` reached from the start ``guess``*. It answers
with an :class:`Equilibrium` (its own state, opaque to the driver, and the numbers the driver
needs) or raises :class:`NotConverged`. Everything that decides *how* it gets there (tolerances,
iteration caps, descent) is fixed when the solver object is made and never changed mid-path;
the one switch per call is ``descent``: a regular corrector step from a predicted start (fails
fast: an expensive failure tells nothing a cheap one does not), or the descent that carries the
state to another branch after the current one has ended (tries hard: it must find a minimum).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

__all__ = ["Equilibrium", "NotConverged", "SolverRefused", "PathSolver", "extrapolation_weights",
           "keep_out_of_wall"]


def extrapolation_weights(loads, load):
    """Weights w_i of the Lagrange polynomial through the points at ``loads``, evaluated at
    ``load``: the extrapolated state is sum_i w_i state_i (the secant for two points)."""
    loads = np.asarray(loads, dtype=float)
    w = np.ones(len(loads))
    for i in range(len(loads)):
        for j in range(len(loads)):
            if j != i:
                w[i] *= (load - loads[j]) / (loads[i] - loads[j])
    return w


def keep_out_of_wall(points, gap, normal, last_gap, wall_gap):
    """The predictor's rule at the indenter's repulsive wall: a surface point that the
    extrapolation puts closer to the indenter than ``wall_gap`` (the adhesion law's zero-traction
    gap), having been farther in the last equilibrium, is moved back along the indenter's
    ``normal`` to ``wall_gap``. Points already in compressive contact keep the extrapolation.

    Why: the extrapolation carries a point entering contact along its last motion (pulled up by
    the attraction) past the wall; its repulsion grows as a high power of the gap, where Newton
    crawls out by a factor of about e in force per iteration. Moved to the wall it converges at
    Newton's rate. ``points`` (n, 2), ``gap``, ``last_gap`` (n), ``normal`` (n, 2; unit, away from
    the indenter). Returns (points, the mask of those moved)."""
    move = (np.asarray(gap) < wall_gap) & (np.asarray(last_gap) >= wall_gap)
    out = np.array(points, dtype=float, copy=True)
    out[move] += (wall_gap - np.asarray(gap)[move])[:, None] * np.asarray(normal)[move]
    return out, move


@dataclass
class Equilibrium:
    """An equilibrium on the path.

    ``load``: the load parameter (indenter depth, strain); ``state``: the solver's own state;
    ``energy``: total potential energy; ``force``: the work conjugate of the load
    (dE/dload: the indenter force P, > 0 compressive); ``unstable_directions``: negative
    eigenvalues of the energy Hessian (0: a stable minimum; None: not known);
    ``iterations``: corrector iterations spent on it; ``measures``: named numbers the scene
    reads (``adhesion_energy``, ``min_gap``, ``contact_segments``, ``surface``, ...);
    ``signature``: a discrete description of the state (the number of contact segments) whose
    change between two equilibria is an event the driver locates."""

    load: float
    state: Any = field(repr=False)
    energy: float
    force: float
    unstable_directions: int | None
    iterations: int = 0
    measures: dict = field(default_factory=dict, repr=False)
    signature: Any = None


class NotConverged(RuntimeError):
    """The solver found no equilibrium from that start (or only an unstable one, when asked for
    a stable one)."""


class SolverRefused(RuntimeError):
    """The solver reached a state its model does not hold (a lattice rising into the part of
    the indenter arc that was not built): the path stops there."""


class PathSolver(Protocol):
    """What the driver needs of a solver."""

    def equilibrate(self, load: float, guess: Any, *, descent: bool = False) -> Equilibrium:
        """The equilibrium at ``load`` from the start ``guess`` (a state of this solver).
        ``descent=False``: a corrector step from a predicted start; ``descent=True``: an energy
        descent to a stable minimum. Raises :class:`NotConverged`."""

    def predict(self, load: float, branch: list) -> Any:
        """Start for ``load`` from the equilibria ``branch`` of one branch (the most recent
        last): their states combined with the weights ``extrapolation_weights([e.load for e in
        branch], load)``; one equilibrium: its configuration with the load moved."""

    def counts(self) -> dict:
        """Work done so far: ``evaluations`` (residual / force evaluations), ``factorizations``
        and any other counter the solver keeps."""
