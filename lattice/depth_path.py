"""The depth path of a rigid indenter on a lattice: approach, then retraction, in adaptive depth
steps (`DepthSteps`), one energy minimum per accepted step. Used by `lattice.indent.indent` (a
block) and `lattice.pulloff.pull_off` (a periodic bilayer): the two differ only in the session.

A session offers: ``positions()``, ``set_positions(x)``, ``relax()`` -> (force evaluations,
iterations, largest residual force, minimiser name), ``contact_force()`` (P, > 0 compressive),
``adhesion_energy()`` (the indenter-solid energy at the last evaluation), ``depth(x)``, index arrays ``indenter`` and ``solid``, ``solid_difference(a, b)`` (the solid's
displacement from state b to state a; a periodic session unwraps x), and for the check of the
dropped part of the arc ``indenter0`` (initial indenter positions), ``arc_top`` and ``rc``.

Steps: a trial state is the last equilibrium with the indenter moved by the step and the solid
extrapolated linearly from the last two equilibria of the same branch (the minimiser then only
removes the O(h^2) error; after a jump the start is the last state). A step is rejected and cut
(down to ``min``) while the force changes by more than ``max_force_change`` or leaves its linear
extrapolation along the branch by more than ``max_force_deviation``; it grows after easy steps.
A step of the smallest size that still fails is a discontinuity the minimiser resolved by
descending to another branch: it is accepted and marked as a jump.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .engine import MinimizationFailed

__all__ = ["DepthSteps", "PathStep", "DepthPath", "DepthPathFailed", "DumpSnapshots", "follow_depth_path"]

PHASES = ("approach", "retraction")


@dataclass
class DepthSteps:
    """Adaptive depth increments (length units).

    A step is rejected (and cut, down to ``min``) when the indenter force changes by more than
    ``max_force_change`` or departs by more than ``max_force_deviation`` from its linear
    extrapolation along the current branch (so steps are long where P(d) is straight and short
    where it bends or jumps); after a step with less than half of both it grows by ``grow`` (up
    to ``max``). A step of size ``min`` that still fails is an unresolved discontinuity: it is
    accepted and marked as a jump. ``max_force_deviation=None`` leaves only the force-change
    rule of `fem.indent.DepthSteps`. ``adaptive=False``: fixed steps of ``initial`` (the paper's
    protocol is ``initial=0.05, adaptive=False``); jumps are then marked where the force changes
    by more than ``max_force_change`` in one step.

    ``fine_max``: on retraction, where the force is more tensile than ``fine_fraction`` times
    the most tensile force met so far, steps are at most ``fine_max``: the pull-off force is the
    most tensile point of a curve that the lattice makes saw-toothed (the contact edge snaps
    from site to site), so it needs a few samples per tooth there and nowhere else.
    """

    initial: float = 0.25
    min: float = 0.01
    max: float = 0.5
    max_force_change: float = 2.0
    max_force_deviation: float | None = 0.1
    grow: float = 1.5
    adaptive: bool = True
    max_steps: int = 2000
    fine_max: float | None = None
    fine_fraction: float = 0.7

    def check(self):
        """Raise ValueError unless the settings describe a usable step control."""
        if not (0 < self.min <= self.initial <= self.max):
            raise ValueError(f"need 0 < min <= initial <= max for the depth steps, got {self!r}")
        for name in ("max_force_change",) + (("max_force_deviation",)
                                             if self.max_force_deviation is not None else ()):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")


@dataclass
class PathStep:
    """One accepted equilibrium, as handed to the caller's ``record``."""

    x: np.ndarray
    depth: float
    force: float
    adhesion_energy: float
    phase: str
    jump: bool
    step: float
    force_evaluations: int      # of this step (its relaxation plus the start guess' evaluation)
    iterations: int
    minimizer: str
    max_residual: float


@dataclass
class DepthPath:
    """The path so far: per accepted step depth, force, adhesion energy, phase, jump; the jumps
    (phase, depth and force before/after, index of the state after the jump); counts per phase."""

    depth: list = field(default_factory=list)
    force: list = field(default_factory=list)
    adhesion_energy: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    jump: list = field(default_factory=list)
    jumps: list = field(default_factory=list)
    accepted: dict = field(default_factory=lambda: dict.fromkeys(PHASES, 0))
    rejected: dict = field(default_factory=lambda: dict.fromkeys(PHASES, 0))
    #: force evaluations of all relaxations, the first one and the rejected ones included
    evaluations: dict = field(default_factory=lambda: dict.fromkeys(PHASES, 0))
    rejected_evaluations: dict = field(default_factory=lambda: dict.fromkeys(PHASES, 0))


class DepthPathFailed(RuntimeError):
    """The path could not be followed; ``reason`` is a short tag, ``path`` the path so far."""

    def __init__(self, message, reason, path):
        super().__init__(message)
        self.reason = reason
        self.path = path


def _detached(path):
    """Pulled off: a jump on retraction, after which |P| is below 5 % of the most tensile force
    and the adhesion energy below 5 % of its largest magnitude along the path. The energy test
    is the FEM's (`fem.indent`): on a wrinkled surface the force of the wrinkles still attached
    after one lets go can pass through zero on its way to tension."""
    idx = [i for i, p in enumerate(path.phase) if p == "retraction"]
    if not any(path.jump[i] for i in idx):
        return False
    most_tensile = min(path.force[i] for i in idx)
    largest_energy = max(abs(e) for e in path.adhesion_energy)
    return (abs(path.force[idx[-1]]) < 0.05 * abs(most_tensile)
            and abs(path.adhesion_energy[idx[-1]]) < 0.05 * largest_energy)


class DumpSnapshots:
    """The ``snapshot`` callback of :func:`follow_depth_path` that appends a frame of the session's
    state to the LAMMPS text dump ``path`` (``session.write_dump``: one counted force evaluation)
    and lists each frame's ``label`` and ``depth`` in ``frames``; a state passed as ``x`` is
    written and the session's own state put back. An existing file at ``path`` is replaced."""

    def __init__(self, session, path):
        self.session, self.path, self.frames = session, os.fspath(path), []
        if os.path.exists(self.path):
            os.remove(self.path)  # frames are appended

    def __call__(self, label, x=None):
        s = self.session
        keep = None
        if x is not None:
            keep = s.positions()
            s.set_positions(x)
        s.write_dump(self.path)
        self.frames.append(dict(label=label, depth=s.depth(s.positions())))
        if keep is not None:
            s.set_positions(keep)


def follow_depth_path(session, steps: DepthSteps, *, max_depth, record: Callable[[PathStep], None],
                      max_force=None, retract_to=None, extrapolate=True,
                      snapshot: Callable | None = None) -> DepthPath:
    """Relax the start, indent to ``max_depth`` (or until P comes back up to ``max_force``), then
    retract until the indenter has pulled off (a jump on retraction after which |P| and the
    adhesion energy are below 5 % of their most tensile and largest values, or nothing left within
    the cutoff), or to depth ``retract_to``.

    ``record(PathStep)`` is called for every accepted state (the start included).
    ``snapshot(label, x=None)``, if given, is called at the start, before (with the state before)
    and after every jump, at the deepest point and at the most tensile retraction state (with it).
    Returns the `DepthPath`; raises `DepthPathFailed` (with the path so far) if a depth cannot be
    reached, more than ``steps.max_steps`` states are needed, or the solid comes within rc of the
    part of the indenter arc that was not kept.
    """
    path = DepthPath()
    lowest0 = float(session.indenter0[:, 1].min())

    def accept(x, force, energy, phase, jump, h, evals, iters, residual, used):
        depth = session.depth(x)
        # the dropped part of the arc must stay out of range of the solid
        if float(x[session.solid, 1].max()) > lowest0 - depth + session.arc_top - session.rc:
            raise DepthPathFailed(
                f"the solid rose to within rc of the dropped part of the indenter arc at depth "
                f"{depth:.4g}; increase max_depth (the kept reach grows with it)",
                "arc truncated", path)
        for name, value in (("depth", depth), ("force", force), ("adhesion_energy", energy),
                            ("phase", phase), ("jump", jump)):
            getattr(path, name).append(value)
        record(PathStep(x, depth, force, energy, phase, bool(jump), float(h), int(evals), int(iters),
                        used, float(residual)))

    evals, iters, residual, used = session.relax()
    path.evaluations["approach"] += evals
    x = session.positions()
    accept(x, session.contact_force(), session.adhesion_energy(), "approach", False, 0.0, evals,
           iters, residual, used)
    if snapshot is not None:
        snapshot("start")
    history = [x]                        # equilibria of the current branch, for the start guess
    branch = [(path.depth[-1], path.force[-1])]   # (depth, force) along the current branch
    best = None                          # (force, positions) most tensile on retraction
    for phase, direction in (("approach", 1.0), ("retraction", -1.0)):
        h = steps.initial
        while True:
            depth, force = path.depth[-1], path.force[-1]
            if phase == "approach":
                # max_force is reached from below (the force starts at 0 and turns tensile)
                if depth >= max_depth - 1e-9 or (max_force is not None and force >= max_force
                                                 and min(path.force) < max_force):
                    break
                target = max_depth
            elif retract_to is not None:
                if depth <= retract_to + 1e-9:
                    break
                target = float(retract_to)
            else:
                # detached, or nothing left within the cutoff (the force is then exactly 0)
                if _detached(path) or (force == 0.0 and depth < max_depth):
                    break
                target = -math.inf
            if len(path.depth) > steps.max_steps:
                raise DepthPathFailed(f"more than {steps.max_steps} depth steps", "max_steps", path)
            h_try = min(h, abs(target - depth))
            most_tensile = min(path.force)
            if (steps.fine_max is not None and phase == "retraction" and most_tensile < 0
                    and force < steps.fine_fraction * most_tensile):
                h_try = min(h_try, steps.fine_max)
            d_new = depth + direction * h_try
            x_old = history[-1]
            x_new = x_old.copy()
            x_new[session.indenter, 1] -= direction * h_try
            if extrapolate and len(history) >= 2:
                d_prev, d_last = session.depth(history[-2]), session.depth(history[-1])
                if abs(d_last - d_prev) > 1e-12:
                    x_new[session.solid] += ((direction * h_try) / (d_last - d_prev)) * \
                        session.solid_difference(history[-1], history[-2])
            session.set_positions(x_new)
            try:
                evals, iters, residual, used = session.relax()
            except MinimizationFailed as exc:
                raise DepthPathFailed(f"{phase}: no converged minimum at depth {d_new:.6g}: {exc}",
                                      str(exc), path) from None
            evals += 1  # the evaluation after scattering the start guess
            path.evaluations[phase] += evals
            # read now: a snapshot evaluates another state before the step is accepted
            new_force, new_energy = session.contact_force(), session.adhesion_energy()
            change = abs(new_force - force) / steps.max_force_change
            if steps.max_force_deviation is not None and len(branch) >= 2:
                (d0, f0), (d1, f1) = branch[-2], branch[-1]
                predicted = f1 + (f1 - f0) * (d_new - d1) / (d1 - d0)
                change = max(change, abs(new_force - predicted) / steps.max_force_deviation)
            at_min = h_try <= steps.min * (1 + 1e-9)
            if steps.adaptive and change > 1.0 and not at_min:
                # the next trial starts from history[-1] again: the session needs no reset
                path.rejected[phase] += 1
                path.rejected_evaluations[phase] += evals
                h = max(h_try * max(0.125, min(0.5, 0.7 / change)), steps.min)
                continue
            x = session.positions()
            d_reached = session.depth(x)
            jump = change > 1.0 if steps.adaptive else abs(new_force - force) > steps.max_force_change
            path.accepted[phase] += 1
            if jump:
                path.jumps.append(dict(phase=phase, depth_before=depth, depth=d_reached,
                                       force_before=force, force_after=new_force,
                                       index=len(path.depth)))
                if snapshot is not None:
                    snapshot(f"{phase}-before-jump-{len(path.jumps)}", x_old)
                    snapshot(f"{phase}-after-jump-{len(path.jumps)}")
                history, branch = [x], [(d_reached, new_force)]
            else:
                history, branch = [history[-1], x], [branch[-1], (d_reached, new_force)]
            accept(x, new_force, new_energy, phase, jump, h_try, evals, iters, residual, used)
            if phase == "retraction" and (best is None or new_force < best[0]):
                best = (new_force, x)
            if change < 0.5 or not steps.adaptive:
                h = min(h_try * (steps.grow if steps.adaptive else 1.0), steps.max)
            else:
                h = h_try
        if phase == "approach" and snapshot is not None:
            snapshot("deepest")
    if best is not None and snapshot is not None:
        snapshot("most-tensile", best[1])
    return path
