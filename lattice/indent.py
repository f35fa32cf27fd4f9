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
(`fem_vs_lattice.physics.adhesion`, Eq. A1).

Loading: the indenter is rigid, moved in displacement control by ``displace_atoms`` and held with
``fix setforce 0 0 0``, whose vector is the force the solid exerts on it (read as the published
scripts read it). ``depth`` d is the indenter's displacement from the start, positive down; its
centre is (L/2, H + initial_gap + R - d). The contact force is

.. math::  P = f_y(\text{solid on indenter}),\qquad P > 0 \text{ compressive (paper Eq. 4)}.

At every depth the energy is minimised to a tolerance on the largest force component by
`lattice.relax.IndenterRelaxation` (shared with `lattice.pulloff`): by default Newton with the
Hessian of the full energy (lattice plus indenter pairs), LAMMPS's CG where Newton finds no
minimum; or (``min_style="cg"``) CG restarted when it stalls, then FIRE. No unconverged state is
accepted. This module builds the session (`IndentationSession`: positions, depth, force,
relaxation); the path in depth is followed by the caller, one relaxed state per depth.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .builders import Grading, Lattice, Material, block, graded_block, indenter_arc
from .engine import Closing, LatticeSession
from .relax import IndenterRelaxation, check_min_style

__all__ = ["DEEPER_ARC", "IndentationLattice", "indentation_lattice", "interacting_reach", "indenter_pair_commands",
           "IndentationSession", "MIN_RADIUS"]

#: The smallest indenter radius accepted: a circle of particles spaced 1 needs R >= 2 to have
#: more than a handful of particles within the interaction range of a lattice site.
MIN_RADIUS = 2.0

#: the remedy where the solid reaches the end of a kept arc that ``max_depth`` sizes
DEEPER_ARC = "increase max_depth (the kept arc grows with it)"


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


def check_block(R, sigma, rc, L, H, initial_gap, max_depth, registry_shift=0.0) -> float:
    """The rules an indentation block must obey before any work (ValueError naming the broken
    one): L even (the published registry puts the axis on a column), R large enough for the
    lattice, rc > sigma, H deep enough for the depth (10 x the penetration, 2 rc) and the arc that
    can interact inside the block with rc to spare. Returns the kept arc's reach
    (`interacting_reach`)."""
    if not (isinstance(registry_shift, (int, float, np.integer, np.floating))
            and 0.0 <= registry_shift < 1.0):
        raise ValueError(f"registry_shift is the indenter axis' offset from the column x = L/2 "
                         f"in lattice spacings, allowed 0 <= s < 1, got {registry_shift!r}")
    if L % 2:
        raise ValueError(f"L must be even so that the indenter's axis x = L/2 is a lattice "
                         f"column (the published registry), got L = {L}")
    if R < MIN_RADIUS:
        raise ValueError(f"indenter radius R = {R:g} is too small for the lattice: "
                         f"need R >= {MIN_RADIUS:g} lattice spacings")
    if not rc > sigma:
        raise ValueError(f"cutoff rc = {rc:g} must exceed sigma = {sigma:g}")
    penetration = max_depth - initial_gap
    if penetration > 0.1 * H:
        raise ValueError(
            f"H = {H} is too small for the depth: the indenter would go {penetration:g} below "
            f"the surface; need H >= 10 x (max_depth - initial_gap) = {10 * penetration:g}")
    if H < 2 * rc:
        raise ValueError(f"H = {H} must be at least 2 rc = {2 * rc:g}")
    reach = interacting_reach(rc, initial_gap, max_depth)
    kept = min(reach, R)
    half_width = R if reach >= R else math.sqrt(max(0.0, 2.0 * R * kept - kept ** 2))
    if half_width + rc + registry_shift > 0.5 * L:
        raise ValueError(
            f"the indenter arc (R = {R:g}, half-width {half_width:.1f} of the part that can "
            f"interact) does not fit the block: need L >= 2 (half-width + rc) = "
            f"{2 * (half_width + rc):.0f}, got L = {L}")
    return reach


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
                        registry_shift=0.0, grading: Grading | None = None):
    """Build the block (graded by `grading` if given, `builders.graded_block`) and the kept arc
    (axis at x = L/2 + registry_shift); groups: bottom, left, right, top, indenter,
    interacting."""
    material = Material(G, lam)
    solid = block(L, H, material) if grading is None else graded_block(L, H, material, grading)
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
                      box=solid.box, periodic_x=False, groups=groups,
                      element_area=solid.element_area, ties=solid.ties)
    arc_top = float(arc[:, 1].max() - arc[:, 1].min())
    box = ((0.0, float(L)), (0.0, float(H + initial_gap + arc_top + 1.0)))
    return IndentationLattice(lattice, n0, indenter, surface, x_axis, arc_top, box)


class IndentationSession(Closing):
    """One LAMMPS session with the block and the rigid indenter, moved by depth.

    ``grading``: a graded block (`builders.Grading`), relaxed by Newton only (min_style
    "newton"; `lattice.relax`)."""

    #: the block is not periodic in x (the pull-off cell's session gives its period)
    period = None

    def __init__(self, G, lam, R, eps, sigma, rc, L, H, *, initial_gap=6.0, max_depth=12.0,
                 force_tolerance=1e-6, neighbor_skin=1.0, registry_shift=0.0, min_style="cg",
                 workdir=None, grading: Grading | None = None):
        check_min_style(min_style, tied=grading is not None)   # before LAMMPS starts
        self.G, self.lam = _positive("G", G), _positive("lam", lam)
        self.R = _positive("R", R)
        self.eps, self.sigma, self.rc = (_positive("eps", eps), _positive("sigma", sigma),
                                         _positive("rc", rc))
        self.L, self.H = _whole("L", L, 2), _whole("H", H, 2)
        self.initial_gap = _positive("initial_gap", initial_gap)
        self.max_depth = _positive("max_depth", max_depth)
        self.reach = check_block(self.R, self.sigma, self.rc, self.L, self.H, self.initial_gap,
                                 self.max_depth, registry_shift)
        self.registry_shift = float(registry_shift)
        #: what widens the kept arc where the solid reaches its end (`interacting_reach`)
        self.arc_remedy = DEEPER_ARC
        self.force_tolerance = _positive("force_tolerance", force_tolerance)
        # rows that can come within rc + skin of the indenter (the surface under it may be
        # compressed, never by half)
        self.skin = _positive("neighbor_skin", neighbor_skin)
        rows = int(math.ceil(2.0 * (self.rc + self.skin)))
        self.model = indentation_lattice(self.G, self.lam, self.R, self.L, self.H,
                                         initial_gap=self.initial_gap, reach=self.reach,
                                         interacting_rows=rows, registry_shift=self.registry_shift,
                                         grading=grading)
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
        self.relaxation = IndenterRelaxation(s, in_reach, indenter=m.indenter,
                                             pair=(self.eps, self.sigma, self.rc),
                                             min_style=min_style, cg_restarts=3)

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
