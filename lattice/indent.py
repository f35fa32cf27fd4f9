r"""Indentation and retraction of a rigid adhesive cylinder on the lattice, in LAMMPS (paper Sec. 4).

Scene (PHYSICS.md, "Adhesion" and "Scene 2"). A substrate block of L x H square elements
(G, lam; atom type 1), bottom row held in x and y, left and right columns held in x (the
paper's "symmetry" sides). The indenter is one layer of particles spaced 1 along a circle of
radius R (type 2, `builders.indenter_arc`), lowest particle on the lattice column x = L/2 (the
published registry; ``registry_shift`` s moves the indenter's axis to x = L/2 + s, e.g. s = 1/2
puts the particles near the contact above the hollows between columns), initially
``initial_gap`` above the surface row y = H. Only the part of the
arc that can ever come within rc of the solid is kept (see `interacting_reach`).

Interaction: ``pair_style lj/cut rc`` with ``pair_coeff 1 2 eps sigma`` only; solid-solid and
indenter-indenter pairs are excluded from the neighbour lists (``neigh_modify exclude type 1 1``,
``exclude type 2 2``; bonded pairs are type 1-1, so ``special_bonds`` does not matter), and only the
top rows of the solid plus the indenter enter the pair neighbour lists at all
(``neigh_modify include``), which makes the pair cost negligible next to the bonds.
``pair_modify shift yes`` changes the reported energy only (forces are the paper's): lj/cut's
energy jumps by V(rc) when a pair crosses the cutoff, and those jumps stall CG's line search
("linesearch alpha is zero"); the shifted energy is the potential of LAMMPS's forces
(`fem_vs_lattice.adhesion`, Eq. A1).

Loading: the indenter is rigid, moved in displacement control by ``displace_atoms`` and held with
``fix setforce 0 0 0``, whose vector is the force the solid exerts on it (read as the published
scripts read it). ``depth`` d is the indenter's displacement from the start, positive down; its
centre is (L/2, H + initial_gap + R - d). The contact force is

.. math::  P = f_y(\text{solid on indenter}),\qquad P > 0 \text{ compressive (paper Eq. 4)}.

At every depth the energy is minimised to a tolerance on the largest force component by
`lattice.relax.IndenterRelaxation` (shared with `lattice.pulloff`): by default Newton with the
Hessian of the full energy (lattice plus indenter pairs), LAMMPS's CG where Newton finds no
minimum; or (``min_style="cg"``) CG restarted when it stalls, then FIRE. No unconverged state is
accepted. The depth path (start guesses extrapolated along the branch, adaptive steps, jumps) is
`lattice.depth_path.follow_depth_path`, shared with `lattice.pulloff`. On approach the pull-in
is the jump that gains the most attraction, on retraction the pull-off is the jump that loses
the most tension; the others are the lattice's contact edge snapping by one site ("trapping"),
or steep stretches just before an instability.

The lattice knows nothing about the contact half-width: `indent` returns the surface row at
every step, and evaluates the caller's ``contact_half_width`` with the caller's ``gap_function``
(the comparison layer's shared definitions) if given.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from .builders import Lattice, Material, block, indenter_arc
from .depth_path import DepthPathFailed, DepthSteps, DumpSnapshots, follow_depth_path
from .engine import Closing, LatticeSession
from .relax import MIN_STYLES, IndenterRelaxation

__all__ = ["DepthSteps", "IndentationFailed", "IndentationLattice", "indentation_lattice",
           "interacting_reach", "indenter_pair_commands", "IndentationSession", "indent"]

#: The smallest indenter radius accepted: a circle of particles spaced 1 needs R >= 2 to have
#: more than a handful of particles within the interaction range of a lattice site.
MIN_RADIUS = 2.0


class IndentationFailed(RuntimeError):
    """The path could not be followed; ``result`` holds everything up to the last accepted step."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


def _positive(name, value):
    if not (isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)
            and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def _whole(name, value, minimum):
    if not (isinstance(value, (int, float, np.integer, np.floating)) and value == int(value)
            and value >= minimum):
        raise ValueError(f"{name} must be a whole number of lattice spacings >= {minimum}, "
                         f"got {value!r}")
    return int(value)


def interacting_reach(rc, initial_gap, max_depth, margin=3.0):
    """Height above its lowest point up to which the indenter arc is kept.

    At the deepest point the lowest particle is ``max_depth - initial_gap`` below the undeformed
    surface y = H; the solid never rises more than ``margin`` above H away from the indenter, so
    particles higher than rc above that level never interact. (The published scripts keep 50.)
    The run checks at every step that no solid atom came within rc of the dropped part.
    """
    return rc + max(0.0, max_depth - initial_gap) + margin


@dataclass
class IndentationLattice:
    """Solid block plus indenter particles as one `Lattice` (indenter atoms last, type 2)."""

    lattice: Lattice
    n_solid: int
    indenter: np.ndarray         # zero-based atom indices of the indenter
    surface: np.ndarray          # zero-based indices of the top row, ordered along x
    x_axis: float
    arc_top: float               # height of the highest kept particle above the lowest one
    box: tuple


def indenter_pair_commands(eps, sigma, neighbor_skin):
    """LAMMPS commands for the indenter-solid L-J pairs only (atom type 1 solid, type 2 indenter,
    pair_style lj/cut set up with the session; the group `interacting` holds the solid rows in
    reach and the indenter)."""
    return (
        # every pair needs coefficients; only 1-2 pairs are ever in a neighbour list
        f"pair_coeff * * 0.0 {sigma:.15g}",
        f"pair_coeff 1 2 {eps:.15g} {sigma:.15g}",
        "pair_modify shift yes",
        f"neighbor {neighbor_skin:.15g} bin",
        "neigh_modify exclude type 1 1 exclude type 2 2",
        "atom_modify first interacting",
        "neigh_modify include interacting",
        "timestep 0.003",  # for FIRE only (metal units, masses 1: ~0.3 of the natural unit)
    )


def indentation_lattice(G, lam, R, L, H, *, initial_gap=6.0, reach, interacting_rows,
                        registry_shift=0.0):
    """Build the block and the kept arc (axis at x = L/2 + registry_shift); groups: bottom, left,
    right, top, indenter, interacting."""
    solid = block(L, H, Material(G, lam))
    x_axis = 0.5 * L + registry_shift
    arc = indenter_arc(R, (x_axis, H + initial_gap + R), reach)
    n0 = solid.n_atoms
    positions = np.vstack([solid.positions, arc])
    atom_type = np.concatenate([solid.atom_type, np.full(len(arc), 2)])
    groups = dict(solid.groups)
    indenter = np.arange(n0, n0 + len(arc))
    groups["indenter"] = indenter
    near_surface = np.flatnonzero(solid.positions[:, 1] >= H - interacting_rows)
    groups["interacting"] = np.concatenate([near_surface, indenter])
    top = solid.groups["top"]
    surface = top[np.argsort(solid.positions[top, 0])]
    lattice = Lattice(positions=positions, atom_type=atom_type, bonds=solid.bonds,
                      bond_type=solid.bond_type, bond_K=solid.bond_K, elements=solid.elements,
                      element_type=solid.element_type, materials=solid.materials,
                      box=solid.box, periodic_x=False, groups=groups)
    arc_top = float(arc[:, 1].max() - arc[:, 1].min())
    box = ((0.0, float(L)), (0.0, float(H + initial_gap + arc_top + 1.0)))
    return IndentationLattice(lattice, n0, indenter, surface, x_axis, arc_top, box)


class IndentationSession(Closing):
    """One LAMMPS session with the block and the rigid indenter, moved by depth."""

    def __init__(self, G, lam, R, eps, sigma, rc, L, H, *, initial_gap=6.0, max_depth=12.0,
                 force_tolerance=1e-6, neighbor_skin=1.0, registry_shift=0.0, min_style="cg",
                 workdir=None):
        if min_style not in MIN_STYLES:
            raise ValueError(f"min_style must be one of {MIN_STYLES}, got {min_style!r}")
        self.G, self.lam = _positive("G", G), _positive("lam", lam)
        self.R = _positive("R", R)
        self.eps, self.sigma, self.rc = (_positive("eps", eps), _positive("sigma", sigma),
                                         _positive("rc", rc))
        self.L, self.H = _whole("L", L, 2), _whole("H", H, 2)
        self.initial_gap = _positive("initial_gap", initial_gap)
        self.max_depth = _positive("max_depth", max_depth)
        if not (isinstance(registry_shift, (int, float, np.integer, np.floating))
                and 0.0 <= registry_shift < 1.0):
            raise ValueError(f"registry_shift is the indenter axis' offset from the column x = L/2 "
                             f"in lattice spacings, allowed 0 <= s < 1, got {registry_shift!r}")
        self.registry_shift = float(registry_shift)
        if self.L % 2:
            raise ValueError(f"L must be even so that the indenter's axis x = L/2 is a lattice "
                             f"column (the published registry), got L = {self.L}")
        if self.R < MIN_RADIUS:
            raise ValueError(f"indenter radius R = {self.R:g} is too small for the lattice: "
                             f"need R >= {MIN_RADIUS:g} lattice spacings")
        if not self.rc > self.sigma:
            raise ValueError(f"cutoff rc = {self.rc:g} must exceed sigma = {self.sigma:g}")
        penetration = self.max_depth - self.initial_gap
        if penetration > 0.1 * self.H:
            raise ValueError(
                f"H = {self.H} is too small for the depth: the indenter would go "
                f"{penetration:g} below the surface; need H >= 10 x (max_depth - initial_gap) "
                f"= {10 * penetration:g}")
        if self.H < 2 * self.rc:
            raise ValueError(f"H = {self.H} must be at least 2 rc = {2 * self.rc:g}")
        self.reach = interacting_reach(self.rc, self.initial_gap, self.max_depth)
        half_width = math.sqrt(max(0.0, 2.0 * self.R * min(self.reach, self.R)
                                   - min(self.reach, self.R) ** 2))
        if self.reach >= self.R:
            half_width = self.R
        if half_width + self.rc + self.registry_shift > 0.5 * self.L:
            raise ValueError(
                f"the indenter arc (R = {self.R:g}, half-width {half_width:.1f} of the part that "
                f"can interact) does not fit the block: need L >= 2 (half-width + rc) = "
                f"{2 * (half_width + self.rc):.0f}, got L = {self.L}")
        self.force_tolerance = _positive("force_tolerance", force_tolerance)
        # rows that can come within rc + skin of the indenter (the surface under it may be
        # compressed, never by half)
        self.skin = _positive("neighbor_skin", neighbor_skin)
        rows = int(math.ceil(2.0 * (self.rc + self.skin)))
        self.model = indentation_lattice(self.G, self.lam, self.R, self.L, self.H,
                                         initial_gap=self.initial_gap, reach=self.reach,
                                         interacting_rows=rows, registry_shift=self.registry_shift)
        m = self.model
        self.session = LatticeSession(
            m.lattice, box=m.box, workdir=workdir, min_style="cg",
            force_tolerance=self.force_tolerance,
            extra_setup=[f"pair_style lj/cut {self.rc:.15g}"])
        s = self.session
        s.commands(*indenter_pair_commands(self.eps, self.sigma, self.skin))
        s.hold("bottom", x=True, y=True)
        s.hold("left", x=True, y=False)
        s.hold("right", x=True, y=False)
        self.indenter_fix = s.hold("indenter", x=True, y=True)
        self.solid = np.arange(m.n_solid)
        self.indenter0 = m.lattice.positions[m.indenter].copy()
        self._lowest = int(np.argmin(self.indenter0[:, 1]))
        self._extra_evaluations = 0   # run 0 after scattering positions, dumps
        in_reach = np.setdiff1d(m.lattice.groups["interacting"], m.indenter)
        self.relaxation = IndenterRelaxation(s, self.solid, in_reach, min_style=min_style,
                                             cg_restarts=3)

    # -- state --------------------------------------------------------------------------
    @property
    def atoms(self):
        return self.model.lattice.n_atoms

    def positions(self):
        return self.session.positions()

    @property
    def force_evaluations(self):
        """All force evaluations so far: minimisers plus single evaluations."""
        return (self.session.force_evaluations + self._extra_evaluations
                + self.relaxation.evaluations)

    def set_positions(self, x):
        self.session.set_positions(x)
        self._extra_evaluations += 1

    def depth(self, x=None):
        x = self.positions() if x is None else x
        return float(self.indenter0[self._lowest, 1] - x[self.model.indenter[self._lowest], 1])

    def center(self, depth):
        return np.array([self.model.x_axis, self.H + self.initial_gap + self.R - depth])

    def force(self):
        """(fx, fy) the solid exerts on the indenter at the last force evaluation."""
        return self.session.held_force(self.indenter_fix)

    def contact_force(self):
        """P = fy, the solid on the indenter (> 0 compressive): the path's force."""
        return float(self.force()[1])

    @property
    def indenter(self):
        return self.model.indenter

    @property
    def arc_top(self):
        return self.model.arc_top

    def adhesion_energy(self):
        """The indenter-solid LJ energy at the last force evaluation (the only pair acting)."""
        return self.session.pair_energy()

    def solid_difference(self, a, b):
        """The solid's displacement from state b to state a (the block is not periodic)."""
        return a[self.solid] - b[self.solid]

    def move_indenter(self, dy):
        self.session.commands(f"displace_atoms indenter move 0.0 {dy:.17g} 0.0 units box")

    def relax(self):
        """Minimise to the force tolerance (`lattice.relax.IndenterRelaxation`). Returns (force
        evaluations, iterations, max force, minimiser used)."""
        return self.relaxation()

    # -- output -------------------------------------------------------------------------
    def write_dump(self, path):
        """Append a frame of the current state to a LAMMPS text dump (see
        `LatticeSession.write_dump`; the paper colours by sigma_yy); one force evaluation."""
        self.session.write_dump(path)
        self._extra_evaluations += 1

    def close(self):
        self.session.close()


def indent(G=2.0, lam=40.0, R=200.0, eps=0.5, sigma=1.5, rc=6.0, L=400, H=200, *,
           initial_gap=6.0, max_depth=9.0, max_force=None, retract_to=None,
           steps: DepthSteps | None = None, force_tolerance=1e-6, neighbor_skin=1.0,
           registry_shift=0.0, min_style="cg", extrapolate=True, contact_half_width: Callable | None = None,
           gap_function: Callable | None = None, equilibrium_gap: float | None = None,
           progress: Callable[[dict], None] | None = None, dump_path=None,
           keep_surfaces=True, workdir=None) -> dict:
    """Indent to ``max_depth`` (or until P comes back up to ``max_force``), then retract until the
    indenter has pulled off (`lattice.depth_path.follow_depth_path`: a jump on retraction after
    which |P| and the adhesion energy are below 5 % of their extremes, or nothing left within the
    cutoff), or to depth ``retract_to`` if given; on a
    stiff (small) domain the surface may follow the indenter above its starting height.

    ``contact_half_width(x, gap, equilibrium_gap, x_axis)``, ``gap_function(points, center, R)
    -> (gap, ...)`` and ``equilibrium_gap``: the shared contact definition, evaluated at every
    step if all three are given. ``dump_path``: a LAMMPS dump (one frame each) at the start,
    before and after every jump, at the deepest point and at the most tensile retraction state.
    ``progress(dict)`` is called after every accepted step. ``registry_shift``: the indenter's
    axis is at x = L/2 + registry_shift (0: the published registry). ``min_style``: "newton" or
    "cg" (`lattice.relax`).

    Returns a dict: ``curve`` (lists ``depth``, ``force``, ``phase``, ``jump``, ``step``,
    ``force_evaluations``, ``iterations``, ``minimizer``, ``max_residual``, ``contact_radius``,
    ``indenter_center``, ``wall_time_s``), ``surfaces`` (per step: reference ``X``, current ``x``,
    ``y`` of the top row, ordered along x), ``jumps`` (``kind`` pull-in/pull-off/jump, phase,
    depths and forces before/after), ``pull_off_force`` (magnitude of the most tensile force on
    retraction), ``pull_off_depth``, ``pull_off_index``, ``pull_off_contact_radius``,
    ``pull_in_depth``, ``pull_in_force`` (just before the approach jump), ``max_force``,
    ``x_axis``, ``atoms``, ``solid_atoms``, ``indenter_atoms``, ``force_evaluations_total``,
    ``rejected_steps``, ``rejected_force_evaluations``, ``accepted_steps``, ``travel``,
    ``relaxations`` (calls, Newton minima, CG and FIRE fallbacks),
    ``wall_time_s``, ``complete``, ``parameters``.
    Raises `IndentationFailed` (with the partial result) if a depth cannot be reached.
    """
    tic = time.perf_counter()
    steps = steps or DepthSteps()
    steps.check()
    if retract_to is not None and not (math.isfinite(retract_to) and retract_to < max_depth):
        raise ValueError(f"retract_to must be a finite depth below max_depth, got {retract_to!r}")
    ind = IndentationSession(G, lam, R, eps, sigma, rc, L, H, initial_gap=initial_gap,
                             max_depth=max_depth, force_tolerance=force_tolerance,
                             neighbor_skin=neighbor_skin, registry_shift=registry_shift,
                             min_style=min_style, workdir=workdir)
    m = ind.model
    X_surface = m.lattice.positions[m.surface, 0]
    measure_a = (contact_half_width is not None and gap_function is not None
                 and equilibrium_gap is not None)
    curve = {k: [] for k in ("depth", "force", "adhesion_energy", "phase", "jump", "step", "force_evaluations",
                             "iterations", "minimizer", "max_residual", "contact_radius",
                             "indenter_center", "wall_time_s")}
    surfaces = []
    snapshot = None if dump_path is None else DumpSnapshots(ind, dump_path)

    def record(s):
        center = ind.center(s.depth)
        xs = s.x[m.surface]
        a = None
        if measure_a:
            gap = np.asarray(gap_function(xs, center, ind.R)[0])
            a = float(contact_half_width(xs[:, 0], gap, equilibrium_gap, m.x_axis))
        for key, value in (("depth", s.depth), ("force", s.force),
                           ("adhesion_energy", s.adhesion_energy), ("phase", s.phase),
                           ("jump", s.jump), ("step", s.step),
                           ("force_evaluations", s.force_evaluations),
                           ("iterations", s.iterations), ("minimizer", s.minimizer),
                           ("max_residual", s.max_residual), ("contact_radius", a),
                           ("indenter_center", [float(c) for c in center]),
                           ("wall_time_s", time.perf_counter() - tic)):
            curve[key].append(value)
        if keep_surfaces:
            surfaces.append({"X": X_surface.tolist(), "x": xs[:, 0].tolist(),
                             "y": xs[:, 1].tolist()})
        if progress is not None:
            progress(dict(phase=s.phase, depth=s.depth, force=s.force, contact_radius=a,
                          jump=s.jump, step=s.step, force_evaluations=s.force_evaluations,
                          wall_time_s=time.perf_counter() - tic))

    def result(path, complete, message=""):
        return _result(curve, surfaces, path, snapshot.frames if snapshot else [], ind, tic, complete, message,
                       keep_surfaces, dict(G=G, lam=lam, R=R, eps=eps, sigma=sigma, rc=rc, L=L, H=H,
                                           initial_gap=initial_gap, max_depth=max_depth,
                                           max_force=max_force, retract_to=retract_to,
                                           steps=asdict(steps),
                                           force_tolerance=force_tolerance,
                                           neighbor_skin=neighbor_skin,
                                           registry_shift=registry_shift, min_style=min_style,
                                           extrapolate=extrapolate,
                                           reach=ind.reach, dump_path=snapshot and snapshot.path))

    try:
        path = follow_depth_path(ind, steps, max_depth=max_depth, max_force=max_force,
                                 retract_to=retract_to, extrapolate=extrapolate, record=record,
                                 snapshot=snapshot)
        return result(path, True)
    except DepthPathFailed as exc:
        raise IndentationFailed(str(exc), result(exc.path, False, exc.reason)) from None
    finally:
        ind.close()


def _label_jumps(jumps):
    """Pull-in: the jump on approach that gains the most attraction. Pull-off: the jump on
    retraction that loses the most tension. Other jumps are the contact edge snapping by a
    lattice site ("trapping") or steep stretches the smallest step did not resolve."""
    for j in jumps:
        j["kind"] = "trapping"
    gains = [j for j in jumps if j["phase"] == "approach" and j["force_after"] < j["force_before"]]
    if gains:
        min(gains, key=lambda j: j["force_after"] - j["force_before"])["kind"] = "pull-in"
    losses = [j for j in jumps if j["phase"] == "retraction" and j["force_before"] < 0
              and j["force_after"] > j["force_before"]]
    if losses:
        max(losses, key=lambda j: j["force_after"] - j["force_before"])["kind"] = "pull-off"


def _result(curve, surfaces, path, snapshots, ind, tic, complete, message, keep_surfaces,
            parameters):
    out = {"curve": {k: list(v) for k, v in curve.items()},
           "jumps": [dict(kind="jump", **j) for j in path.jumps],
           "complete": complete, "message": message}
    retraction = [i for i, p in enumerate(curve["phase"]) if p == "retraction"]
    if retraction:
        i = min(retraction, key=lambda k: curve["force"][k])
        f = curve["force"][i]
        out.update(pull_off_force=-f if f < 0 else 0.0, pull_off_depth=curve["depth"][i],
                   pull_off_index=i, pull_off_contact_radius=curve["contact_radius"][i])
    else:
        out.update(pull_off_force=None, pull_off_depth=None, pull_off_index=None,
                   pull_off_contact_radius=None)
    _label_jumps(out["jumps"])
    pull_in = [j for j in out["jumps"] if j["kind"] == "pull-in"]
    out["pull_in_depth"] = pull_in[0]["depth_before"] if pull_in else None
    out["pull_in_force"] = pull_in[0]["force_before"] if pull_in else None
    out["max_force"] = max(curve["force"]) if curve["force"] else None
    if keep_surfaces:
        out["surfaces"] = list(surfaces)
    out["snapshots"] = list(snapshots)
    out["x_axis"] = ind.model.x_axis
    out["atoms"] = ind.atoms
    out["solid_atoms"] = ind.model.n_solid
    out["indenter_atoms"] = len(ind.model.indenter)
    out["force_evaluations_total"] = int(ind.force_evaluations)
    out["relaxations"] = dict(ind.relaxation.counts)
    out["rejected_steps"] = sum(path.rejected.values())
    out["rejected_force_evaluations"] = sum(path.rejected_evaluations.values())
    out["accepted_steps"] = max(0, len(curve["depth"]) - 1)
    out["travel"] = float(np.abs(np.diff(curve["depth"])).sum()) if curve["depth"] else 0.0
    out["wall_time_s"] = time.perf_counter() - tic
    out["parameters"] = parameters
    return out
