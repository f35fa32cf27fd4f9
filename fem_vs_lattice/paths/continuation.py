"""The one path-following driver: quasi-static continuation in a load parameter through snaps.

Every scene is a sequence of phases (approach to a depth and retraction; compression to a
strain), each a monotone march of the load. The driver follows the *stable* branch:

1. **Predictor**: the polynomial extrapolation of the state through the last equilibria of
   the current branch (``predictor_order + 1`` of them; fewer just after a jump, down to the
   last configuration with the load moved), by the solver's
   :meth:`~fem_vs_lattice.paths.equilibrium.PathSolver.predict` with the Lagrange weights of
   :func:`~fem_vs_lattice.paths.equilibrium.extrapolation_weights`.
2. **Corrector**: the solver's equilibrium from that start at the new load, a regular
   (fail-fast) Newton run. The step is accepted when the corrector converged to a *stable*
   equilibrium (no negative eigenvalue in the inertia of the factorisation), on the same
   branch (its ``signature``, e.g. the contact segments, unchanged) and the force changed by
   at most ``max_force_change`` and left the branch's linear trend by at most
   ``max_force_deviation`` (the curve's resolution).
3. **Event location by bisection on the load**: any other outcome halves the step and keeps
   the failed load as the end of a bracket; after each success inside a bracket the failed
   load is tried again from the nearer start (a step that was only too long then succeeds and
   the bracket is gone). A trial of the smallest length ``tolerance`` that still fails locates
   the end of the stable branch (a fold: pull-in, pull-off, a wrinkle letting go) to within
   ``tolerance`` in the load (to ``pull_off_tolerance`` where that end may set the pull-off
   force: :func:`_end_tolerance`). On a sawtooth (``periodic_ends``: the lattice's contact edge
   snapping site by site) the steps aim at the end that the phase's last three, equally
   spaced, ends predict: one ``tolerance`` short of it, then probes of that length
   (:func:`_aimed_step`); an end that comes earlier fails the aimed step and is bisected.
4. **Jump**: at a located branch end the solver descends (``descent=True``) from the last
   stable state with the load at the far end of the bracket, onto the branch it lands on. The
   point is marked as a jump when its force leaves the old branch's linear trend by more than
   ``jump_force`` (also a converged smallest step that changed the force that much: the
   corrector itself descended).
5. **Step size**: after an accepted step the next is ``h * min(g, 0.7 / change)``, with
   ``change`` the step's force (and adhesion energy) change over its resolution, within [h / 2, ``grow`` h] and [``tolerance``, ``max``], with ``g = grow`` while the
   corrector took at most ``target_iterations`` and ``target_iterations / iterations`` above:
   the iteration-count rule, bounded by the curve's resolution. A tight corrector's count
   grows slowly with the step (FEM JKR in contact: 4 iterations at a step of 0.1, 7-9 at 0.25,
   so longer steps cost fewer iterations per unit load), so the rule brakes only steps near the
   corrector's cap (8 of the FEM's 10 iterations, of the lattice's 12).

The pull-off force is the most tensile force of the retraction; every bracketed local minimum
that is more tensile than all forces before it is located by successive parabolic interpolation
(:func:`_refine_minimum`, :func:`fem_vs_lattice.paths.measures.parabola_vertex`) to within
``tolerance`` in the load.

The driver never returns a half-followed path: :class:`PathFailed` carries what was reached.
It keeps the solver states that later steps and snapshots need and drops the others
(:func:`_release_states`).
A path can be saved to a checkpoint file at intervals and resumed (:func:`follow_path`): an
``.npz`` of the points' arrays and JSON of the rest (:mod:`.checkpoint`, no pickle), written
atomically. A checkpoint that cannot be read is named on stderr and the path starts afresh.
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path as FilePath
from typing import Callable

import numpy as np

from fem.files import Unreadable, say_unreadable

from fem_vs_lattice.paths.checkpoint import load as load_checkpoint, save as save_checkpoint
from fem_vs_lattice.paths.equilibrium import Equilibrium, NotConverged, PathSolver, SolverRefused
from fem_vs_lattice.paths.measures import detached, parabola_vertex

__all__ = ["PathControls", "Phase", "PathPoint", "Path", "PathFailed", "follow_path", "depth_phases"]


@dataclass(frozen=True)
class PathControls:
    """Step control of :func:`follow_path` (load units). ``tolerance``: the smallest step, to
    which the end of a branch (and a change of signature) is located; ``initial``: the first
    step of a phase and after a jump; ``target_iterations``: corrector iterations per step the
    step size aims at; ``max_force_change``: the largest force change of an accepted step (the
    curve's resolution), ``max_energy_change``: the largest change of the measure
    ``adhesion_energy`` per contact segment (the signature, where it is a count): the contact
    edge's travel per step, which keeps a step from crossing the snap of an edge that sticks
    (a lattice site, a P1 node) unseen, ``max_force_deviation``: the largest departure of the
    force from the branch's linear trend (the secant predictor's error, O(h^2) on a smooth
    branch): a step across a snap to a nearby branch that is stable at both ends changes the
    force little but leaves the trend, ``jump_force`` (default ``max_force_change``): a force change off the
    branch's trend at the smallest step that marks a jump; ``predictor_order``: the degree of
    the polynomial extrapolation of the state through the last points of the branch (1: the
    secant); ``max_points``: a path longer than this fails; ``periodic_ends``: aim the steps at
    the branch end that the phase's last ends predict (:func:`_expected_end`);
    ``pull_off_tolerance`` (None: ``tolerance``; at most ``tolerance``): the tolerance to which a
    branch end that may set the pull-off force is located (:func:`_end_tolerance`), and the
    parabolic refinement's (:func:`_refine_minimum`)."""

    initial: float = 0.25
    tolerance: float = 0.02
    max: float = 1.0
    grow: float = 2.0
    target_iterations: int = 8
    max_force_change: float = math.inf
    max_energy_change: float = math.inf
    max_force_deviation: float = math.inf
    jump_force: float | None = None
    predictor_order: int = 1
    max_points: int = 5000
    periodic_ends: bool = False
    pull_off_tolerance: float | None = None

    def check(self):
        if not (0 < self.tolerance <= self.initial <= self.max):
            raise ValueError(f"need 0 < tolerance <= initial <= max for the path steps, got {self!r}")
        if not (self.grow >= 1 and self.target_iterations >= 1 and self.max_force_change > 0):
            raise ValueError(f"need grow >= 1, target_iterations >= 1, max_force_change > 0, got {self!r}")
        if self.pull_off_tolerance is not None and not self.pull_off_tolerance > 0:
            raise ValueError(f"need pull_off_tolerance > 0 (or None), got {self!r}")

    @property
    def jump(self):
        return self.max_force_change if self.jump_force is None else self.jump_force

    @property
    def pull_off_step(self):
        """The smallest step at a branch end that may set the pull-off force."""
        return self.tolerance if self.pull_off_tolerance is None else min(self.tolerance, self.pull_off_tolerance)


@dataclass(frozen=True)
class Phase:
    """One monotone march of the load: ``direction`` +1 or -1, until the load reaches
    ``target`` (None: no bound), the force reaches ``max_force`` (approach only), or, for
    ``until_detached``, the indenter has let go (:func:`fem_vs_lattice.paths.measures.detached`). ``refine_minimum``: the force minima of the
    phase are refined (the pull-off force of a retraction)."""

    name: str
    direction: float
    target: float | None = None
    max_force: float | None = None
    until_detached: bool = False
    refine_minimum: bool = False


def depth_phases(max_depth, retract_to=None, max_force=None):
    """The indentation path: approach to ``max_depth`` (or until the force reaches
    ``max_force``), then retraction to ``retract_to`` or, if None, until pulled off."""
    return (Phase("approach", 1.0, float(max_depth), max_force=max_force),
            Phase("retraction", -1.0, None if retract_to is None else float(retract_to),
                  until_detached=retract_to is None, refine_minimum=True))


@dataclass
class PathPoint:
    """An accepted equilibrium of the path with how it was reached."""

    equilibrium: Equilibrium
    phase: str
    step: float                  # load step from the point before (0 for the start)
    jump: bool = False           # the force left the branch's trend here (a snap)
    descent: bool = False        # reached by the solver's descent after the branch ended
    refined: bool = False        # inserted at a parabola vertex (pull-off refinement)

    @property
    def load(self):
        return self.equilibrium.load

    @property
    def force(self):
        return self.equilibrium.force


@dataclass
class Path:
    """The followed path: ``points`` in path order, ``jumps`` (dicts: phase, load before and
    after, force before and after, descent), ``counts`` (corrector runs, rejected trials by
    reason, descents; the solver's evaluations and factorisations; ``cost``: per kind of solver
    call, see :func:`_charge`), ``wall_time_s``, ``cpu_time_s`` (the process's CPU time, all its
    threads and LAMMPS's included, one MPI rank's: on a shared machine it grows less with the
    other runs than the wall time, though on a virtual machine it grows too),
    ``complete``, ``message`` and ``resumed`` (per resume from a checkpoint: the ``phase`` and
    ``load`` of its last point and the path's ``wall_time_s`` and ``cpu_time_s`` up to it)."""

    points: list = field(default_factory=list)
    jumps: list = field(default_factory=list)
    stepping: dict = field(default_factory=dict)   # the phase's step and bracket, for a resume
    counts: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    complete: bool = False
    message: str = ""
    resumed: list = field(default_factory=list)


class PathFailed(RuntimeError):
    """The path could not be followed further; ``path`` holds what was reached."""

    def __init__(self, message, path: Path):
        super().__init__(message)
        self.path = path


_REASONS = ("not_converged", "unstable", "signature", "force_change")
#: successive parabolic refinements of one pull-off minimum at most (`_refine_minimum`)
MAX_REFINEMENTS = 4
#: the reach of an aimed branch end (`_expected_end`, `_aimed_step`), in path tolerances: the
#: spacing of the last three ends may differ by this much, and the probes go on to this far past
#: the expected end (the lattice's teeth lengthen by about 1 / R per tooth as a JKR contact widens;
#: the paths benchmark's ``lattice-jkr-*`` cases)
AIM_REACH = 3
#: the kinds of solver call a path's cost is split into (`_charge`)
_KINDS = ("accepted", "rejected", "descent", "refinement")


def _no_cost():
    return dict(calls=0, evaluations=0, factorizations=0, seconds=0.0)


def _meter(solver):
    """The solver's evaluation and factorisation counts and the clock, before a call."""
    c = solver.counts()
    return c.get("evaluations", 0), c.get("factorizations", 0), time.perf_counter()


def _charge(solver, counts, kind, metered):
    """Charge the solver's work since ``metered`` (`_meter`) to ``kind``: a corrector whose step
    was accepted, one rejected (too long, or the end of the branch), a descent after a branch's
    end, a pull-off refinement. Where a path's evaluations and factorisations go, per kind."""
    cost = counts.setdefault("cost", {}).setdefault(kind, _no_cost())   # a checkpoint from before the split
    e, f, t = _meter(solver)
    cost["calls"] += 1
    cost["evaluations"] += e - metered[0]
    cost["factorizations"] += f - metered[1]
    cost["seconds"] += t - metered[2]


def follow_path(solver: PathSolver, start: Equilibrium, phases, controls: PathControls = PathControls(), *,
                progress: Callable[[PathPoint], None] | None = None, checkpoint=None,
                checkpoint_every: float = 300.0, key=None) -> Path:
    """Follow the stable path of ``solver`` from the equilibrium ``start`` through ``phases``
    (see the module docstring). ``progress(point)`` is called for every accepted point.
    ``checkpoint``: a file the path is saved to every ``checkpoint_every`` seconds and at the
    end of each phase, resumed from if it exists (its ``key``, JSON-ready data that decides the
    path, and the controls must equal this call's, else ValueError; an unreadable one is named
    on stderr and replaced by a fresh path) and removed when the path is complete. The
    solver's states must be arrays, numbers or dataclasses of those of ``start.state``'s type.
    Returns the :class:`Path`; raises :class:`PathFailed`."""
    controls.check()
    tic, cpu = time.perf_counter(), time.process_time()
    path = Path(points=[PathPoint(start, phases[0].name, 0.0)])
    path.counts = dict(correctors=0, descents=0, refinements=0, **{f"rejected_{r}": 0 for r in _REASONS},
                       cost={kind: _no_cost() for kind in _KINDS})
    first_phase, elapsed_before, cpu_before = 0, 0.0, 0.0
    identity = json.dumps({"key": key, "controls": asdict(controls)}, sort_keys=True, default=_plain_number)
    saved = _read_checkpoint(checkpoint, start) if checkpoint is not None and FilePath(checkpoint).exists() else None
    if saved is not None:
        if saved["identity"] != identity:
            raise ValueError(f"checkpoint {checkpoint} is of another path: delete it or pass another file")
        path, first_phase = saved["path"], saved["phase_index"]
        elapsed_before, cpu_before = saved["wall_time_s"], saved["cpu_time_s"]
        last = path.points[-1]
        path.resumed.append(dict(phase=last.phase, load=last.load, wall_time_s=elapsed_before,
                                 cpu_time_s=cpu_before))
        print(f"checkpoint {checkpoint}: resumed at {last.phase} {last.load:.6g} ({len(path.points)} points, "
              f"{elapsed_before:.0f} s before)", file=sys.stderr, flush=True)
    last_save = [time.perf_counter()]

    def clock():
        path.wall_time_s = elapsed_before + time.perf_counter() - tic
        path.cpu_time_s = cpu_before + time.process_time() - cpu

    def save(phase_index):
        if checkpoint is not None:
            clock()
            save_checkpoint(checkpoint, dict(identity=identity, path=path, phase_index=phase_index,
                                             wall_time_s=path.wall_time_s, cpu_time_s=path.cpu_time_s))
            last_save[0] = time.perf_counter()

    def finish(complete, message=""):
        path.complete, path.message = complete, message
        clock()
        path.counts.update({f"solver_{k}": v for k, v in solver.counts().items()})
        return path

    for phase_index, phase in enumerate(phases):
        if phase_index < first_phase:
            continue
        try:
            _follow_phase(solver, path, phase, controls, progress,
                          lambda: time.perf_counter() - last_save[0] >= checkpoint_every
                          and save(phase_index))
        except (PathFailed, SolverRefused) as exc:
            raise PathFailed(str(exc), finish(False, str(exc))) from None
        save(phase_index + 1)
    if checkpoint is not None and FilePath(checkpoint).exists():
        FilePath(checkpoint).unlink()
    return finish(True)


def _plain_number(x):
    """A numpy scalar of a path's key as a JSON number."""
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"a path's key holds JSON-ready data only, not a {type(x).__name__}")


def _read_checkpoint(file, start):
    """The saved dict (``identity``, ``path``, ``phase_index``, ``wall_time_s``, ``cpu_time_s``) of
    ``file``, or None when it cannot be read (named on stderr)."""
    types = [Path, PathPoint, Equilibrium]
    if dataclasses.is_dataclass(start.state):
        types.append(type(start.state))
    try:
        saved = load_checkpoint(file, types)
        if not (isinstance(saved, dict) and isinstance(saved.get("path"), Path)
                and isinstance(saved.get("identity"), str) and isinstance(saved.get("phase_index"), int)
                and isinstance(saved.get("wall_time_s"), float) and isinstance(saved.get("cpu_time_s"), float)
                and saved["path"].points):
            raise Unreadable("not a path checkpoint")
    except Unreadable as exc:
        say_unreadable(file, exc, "starting the path afresh", what="checkpoint")
        return None
    return saved


def _branch(path, order):
    """Up to ``order + 1`` points of the current branch, the last one last: the most recent
    points with distinct loads, back to the last jump (the first point of its branch). A descent
    that landed on the branch's trend (not a jump) is a point of the same branch: its corrector
    failed from a start of too low an order (the last configuration with only the load moved,
    as right after a jump, can sit where the lattice's adhesive pairs curve the energy
    downwards), and a branch cut there would give every later step that start again."""
    branch = []
    for p in reversed(path.points):
        if all(abs(p.load - q.load) > 1e-12 for q in branch):
            branch.insert(0, p)
        if p.jump or len(branch) > order:
            break
    return branch


def _phase_done(path, phase):
    last = path.points[-1]
    d = phase.direction
    if phase.target is not None and d * (phase.target - last.load) <= 1e-12 * max(1.0, abs(phase.target)):
        return True
    if phase.max_force is not None and last.phase == phase.name and last.force >= phase.max_force:
        return True
    if phase.until_detached and last.phase == phase.name:
        return detached(path.points, phase.name)
    return False


def _follow_phase(solver, path, phase, controls, progress, maybe_save):
    d = phase.direction
    resumed = path.stepping.get("phase") == phase.name
    h, bracket = (path.stepping["h"], path.stepping["bracket"]) if resumed else (controls.initial, None)
    counts = path.counts
    while not _phase_done(path, phase):
        path.stepping = dict(phase=phase.name, h=h, bracket=bracket)
        if len(path.points) >= controls.max_points:
            raise PathFailed(f"{phase.name}: more than {controls.max_points} points", path)
        branch = _branch(path, controls.predictor_order)
        last, before = branch[-1], (branch[-2] if len(branch) > 1 else None)
        if phase.target is not None:
            h = min(h, abs(phase.target - last.load))
        if bracket is not None:
            h = min(h, abs(bracket - last.load))
        tol, end_tol = controls.tolerance, _end_tolerance(path, phase, controls, last)
        controlled = None                # the step control's h where an aimed step replaces it
        if controls.periodic_ends and bracket is None:
            aimed = _aimed_step(_expected_end(path.points, phase, controls.tolerance), last.load, d,
                                controls.tolerance)
            if aimed is not None and aimed < h:
                controlled, h = h, aimed
        h = max(h, min(end_tol, abs(phase.target - last.load)) if phase.target is not None else end_tol)
        load = last.load + d * h
        at_min, at_end = h <= tol * (1 + 1e-9), h <= end_tol * (1 + 1e-9)
        counts["correctors"] += 1
        reason, new = None, None
        metered = _meter(solver)
        try:
            new = solver.equilibrate(load, solver.predict(load, [p.equilibrium for p in branch]))
            if new.unstable_directions:
                reason = "unstable"
            elif new.signature != last.equilibrium.signature:
                reason = "signature"
            else:
                ratio = _change_ratio(last.equilibrium, new, controls)
                if before is not None and math.isfinite(controls.max_force_deviation):
                    ratio = max(ratio, abs(new.force - _trend(before, last, load))
                                / controls.max_force_deviation)
                if ratio > 1.0:
                    reason = "force_change"
        except NotConverged:
            reason = "not_converged"
        # the point is taken unless the step is shortened or the branch ended (a descent follows)
        taken = reason is None or (at_min and reason not in ("not_converged", "unstable"))
        _charge(solver, counts, "accepted" if taken else "rejected", metered)
        branch_end = reason in ("not_converged", "unstable")
        if reason is not None and not (at_end if branch_end else at_min):
            counts[f"rejected_{reason}"] += 1
            if reason == "force_change":
                # resolution, not an event: shorten by the excess (the change is about linear in h)
                h = max(tol, h * max(0.125, min(0.5, 0.7 / ratio)))
            else:
                bracket, h = load, max(end_tol if branch_end else tol, 0.5 * h)
            continue
        descent = branch_end
        if descent:
            # the stable branch has ended within `end_tol` of last.load: descend onto another one
            counts["descents"] += 1
            metered = _meter(solver)
            try:
                new = solver.equilibrate(load, solver.predict(load, [last.equilibrium]), descent=True)
            except NotConverged as exc:
                raise PathFailed(f"{phase.name}: the branch ended between {last.load:.6g} and {load:.6g} "
                                 f"and the descent from the last stable state found no minimum: {exc}",
                                 path) from None
            finally:
                _charge(solver, counts, "descent", metered)
            if new.unstable_directions:
                raise PathFailed(f"{phase.name}: the descent at {load:.6g} ended at an unstable "
                                 f"equilibrium ({new.unstable_directions} negative directions)", path)
        trend = last.force if before is None else _trend(before, last, load)
        jump = (at_min or descent) and abs(new.force - trend) > controls.jump
        point = PathPoint(new, phase.name, h, jump=jump, descent=descent)
        path.points.append(point)
        if jump:
            path.jumps.append(dict(phase=phase.name, load_before=last.load, load=new.load,
                                   force_before=last.force, force_after=new.force, descent=descent,
                                   index=len(path.points) - 1))
        if progress is not None:
            progress(point)
        if bracket is not None and d * (new.load - bracket) >= -1e-12 * max(1.0, abs(bracket)):
            bracket = None
        if jump or descent:
            h, bracket = controls.initial, None
        elif controlled is not None:
            h = controlled               # an aimed step says nothing of the branch's resolution
        elif bracket is None:
            growth = (controls.grow if new.iterations <= controls.target_iterations
                      else controls.target_iterations / new.iterations)
            ratio = _change_ratio(last.equilibrium, new, controls)
            if ratio > 0:
                growth = min(growth, 0.7 / ratio)
            h = min(max(tol, h * min(max(growth, 0.5), controls.grow)), controls.max)
        if phase.refine_minimum:
            _refine_minimum(solver, path, phase, counts, controls.pull_off_step)
        _release_states(path, controls.predictor_order + 2)
        path.stepping = dict(phase=phase.name, h=h, bracket=bracket)
        maybe_save()


def _end_tolerance(path, phase, controls, last):
    """The tolerance to which a branch end ahead of ``last`` is located (the bisection's smallest
    step): ``controls.pull_off_step`` where that end may set the pull-off force (a phase whose
    force minima are refined, ``last`` tensile and the most tensile point of the phase so far),
    else ``controls.tolerance``. Event location to the accuracy of the result: a coarse tolerance
    follows a path through its many small snaps (the lattice's contact edges letting go site by
    site under a wide indenter) in a fraction of the steps, and the snap that ends the most
    tensile stretch is still located finely; the path is stepped at the coarse tolerance
    elsewhere (the force's resolution, changes of the signature). Located only to the coarse
    tolerance, the pull-off force is off by up to the force's change over one such step (the
    ``pulloff-lattice-step-*`` records of the report's graded-lattice section)."""
    fine = controls.pull_off_step
    if fine >= controls.tolerance or not phase.refine_minimum or last.phase != phase.name or last.force >= 0:
        return controls.tolerance
    if any(p.force < last.force for p in path.points if p.phase == phase.name):
        return controls.tolerance
    return fine


def _expected_end(points, phase, tolerance):
    """The load where the current branch of ``phase`` is expected to end, or None: the last
    branch end plus the distance between the last two, where the last three ends (each the
    last stable load before a descent) are about equally spaced (the two distances within
    :data:`AIM_REACH` ``tolerance`` of each other). The rule of a sawtooth path: the lattice's
    contact edge snaps site by site, each snap a fold about one site's travel of the edge after
    the last."""
    ends = []
    for i in range(len(points) - 1, 0, -1):
        if points[i].phase != phase.name:
            break
        if points[i].descent and points[i - 1].phase == phase.name:
            ends.append(points[i - 1].load)
            if len(ends) == 3:
                break
    if len(ends) < 3:
        return None
    period, before = ends[0] - ends[1], ends[1] - ends[2]
    if phase.direction * period <= 0 or abs(period - before) > AIM_REACH * tolerance:
        return None
    return ends[0] + period


def _aimed_step(end, load, direction, tolerance):
    """The step from ``load`` towards an expected branch ``end`` (`_expected_end`), or None: to
    one ``tolerance`` short of it where it is further than two tolerances, else the smallest
    step (a probe: where it fails, the branch's end is located to the tolerance), until the
    load is :data:`AIM_REACH` tolerances past the expected end, where the step control takes
    over again. A branch that ends earlier fails the aimed step and is bisected as any other."""
    if end is None:
        return None
    room = direction * (end - load)
    if room >= 2.0 * tolerance:
        return room - tolerance
    return tolerance if room > -AIM_REACH * tolerance * (1 - 1e-9) else None


def _trend(before, last, load):
    """The force at ``load`` on the line through two points of a branch."""
    return last.force + (last.force - before.force) * (load - last.load) / (last.load - before.load)


def _change_ratio(old, new, controls):
    """The step's change against the resolution: the largest of |dP| / max_force_change and
    |d adhesion_energy| / (max_energy_change x contact segments, the fewer of both ends)."""
    ratio = abs(new.force - old.force) / controls.max_force_change
    e0, e1 = old.measures.get("adhesion_energy"), new.measures.get("adhesion_energy")
    if e0 is not None and e1 is not None and math.isfinite(controls.max_energy_change):
        segments = [s for s in (old.signature, new.signature) if isinstance(s, int)]
        ratio = max(ratio, abs(e1 - e0) / (controls.max_energy_change * max(1, min(segments, default=1))))
    return ratio


def _release_states(path, recent):
    """Drop the solver states no later step or snapshot needs (a paper-size lattice state is
    tens of MB): kept are the last ``recent`` points, the start, the last point of each phase,
    the points on both sides of every jump and the most tensile point of each phase."""
    pts = path.points
    keep = {0, *range(max(0, len(pts) - recent), len(pts))}
    for j in path.jumps:
        keep.update((j["index"] - 1, j["index"]))
    for i in range(len(pts) - 1):
        if pts[i].phase != pts[i + 1].phase:
            keep.add(i)
    for name in {p.phase for p in pts}:
        keep.add(min((i for i, p in enumerate(pts) if p.phase == name), key=lambda i: pts[i].force))
    for i, p in enumerate(pts):
        if i not in keep:
            p.equilibrium.state = None


def _refine_minimum(solver, path, phase, counts, tolerance):
    """A bracketed local minimum of the force on retraction (three points of one branch, the
    middle lowest) more tensile than every force of the phase before it, located by successive
    parabolic interpolation: an equilibrium at the vertex of the parabola through the lowest
    point and its two neighbours (predicted from the three), inserted in load order, again
    through the new lowest point and its neighbours until a vertex came within ``tolerance``
    (the path's smallest step) of the lowest point before it, at most :data:`MAX_REFINEMENTS`
    times. One parabola through points several steps apart misses a skewed top by the cubic
    term; located to the tolerance in load, the force is off only to second order in it."""
    pts = path.points
    if len(pts) < 3 or any(p.phase != phase.name or p.refined for p in pts[-3:]) or pts[-1].jump \
            or pts[-2].jump:
        return
    a, b, c = pts[-3:]
    if not (b.force < a.force and b.force < c.force):
        return
    earlier = [p.force for p in pts[:-3] if p.phase == phase.name]
    if earlier and b.force > min(earlier):
        return
    low = len(pts) - 2                         # the lowest point's index; its neighbours bracket it
    for _ in range(MAX_REFINEMENTS):
        a, b, c = pts[low - 1:low + 2]
        vertex = parabola_vertex([a.load, b.load, c.load], [a.force, b.force, c.force])
        if vertex is None:
            return
        counts["refinements"] += 1
        metered = _meter(solver)
        try:
            new = solver.equilibrate(vertex, solver.predict(vertex, [p.equilibrium for p in (a, b, c)]))
        except NotConverged:
            return
        finally:
            _charge(solver, counts, "refinement", metered)
        if new.unstable_directions:
            return
        point = PathPoint(new, phase.name, min(abs(vertex - p.load) for p in (a, b, c)), refined=True)
        index = low + 1 if (vertex - b.load) * (c.load - b.load) > 0 else low
        pts.insert(index, point)
        for j in path.jumps:
            if j["index"] >= index:
                j["index"] += 1
        low = index if new.force < b.force else (low if index > low else low + 1)
        if abs(vertex - b.load) < tolerance:
            return
