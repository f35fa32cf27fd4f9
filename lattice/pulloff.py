r"""Pull-off of a rigid adhesive cylinder from a compressed (wrinkled) periodic bilayer, in LAMMPS
(paper Sec. 5, Figs. 4-6).

Three stages:

1. **Compression** (`compressed_bilayer`): the periodic bilayer of `lattice.wrinkle` (bottom row
   held in y) is compressed to ``strain`` by energy minimisation only (no MD): the flat state is
   compressed to just past the lattice's own onset strain, the critical mode is added as an
   imperfection (`seed_imperfection`, with its small period-doubling component) at the amplitude
   that minimises the energy along it, then the strain is raised in increments. At strain 0 there
   is nothing to compute. The result (positions, box length) is decided by
   `compression_parameters` alone: the caller caches it under them, so an eps sweep or a resumed
   run never recomputes it.
2. **Indentation** and 3. **retraction** (`pull_off`): a new LAMMPS session holds the compressed
   solid (type 1, bottom row held in y, periodic in x) and a rigid arc of L-J particles spaced 1 on
   a circle of radius R (type 2). The solid is translated in x (a symmetry of the periodic cell)
   so that its highest surface atom sits under the indenter's axis, x = box / 2: the indenter meets
   a wrinkle crest first and the contact is symmetric. The lowest indenter particle starts
   ``initial_gap`` above that atom. Interaction, loading and the force read are those of
   `lattice.indent` (PHYSICS.md, "Adhesion"): ``lj/cut`` for indenter-solid pairs only
   (``pair_modify shift yes`` changes the energy only, so CG's line search sees the potential of
   LAMMPS's forces), only the top rows and the indenter in the pair neighbour lists, the indenter
   moved in displacement control and held by ``fix setforce``, whose vector is the force the
   solid exerts on it, P = f_y > 0 compressive. Depth d > 0 is down from the start.

The path in depth is followed by the caller, one relaxed state per depth, as for the block of
`lattice.indent`: a wrinkled surface detaches wrinkle by wrinkle. Contact segments, which wrinkle
detached, and the normalised pull-off force are defined in the comparison layer. Every depth
step is relaxed by `lattice.relax.IndenterRelaxation`, as in `lattice.indent` (Newton with the
full Hessian by default, CG where it finds no minimum).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from .builders import Grading, Lattice, Material, bilayer, graded_bilayer, indenter_arc
from .engine import Closing, LatticeSession
from .indent import MIN_RADIUS, indenter_pair_commands, interacting_reach
from .relax import IndenterRelaxation, check_min_style
from .wrinkle import BilayerCompression, seed_imperfection

__all__ = ["CompressedBilayer", "compression_parameters", "compressed_bilayer", "PulloffSession"]

#: Version of the compression protocol, one of `compression_parameters` (bump it when the
#: protocol changes).
COMPRESSION_PROTOCOL = 2


@dataclass
class CompressedBilayer:
    """Equilibrium of the periodic bilayer compressed to ``strain`` (atom order of `bilayer`)."""

    positions: np.ndarray        # (n, 2), x unwrapped
    box_length: float            # L (1 - strain)
    strain: float
    critical_strain: float | None  # the lattice's onset (None at strain 0: not computed)
    force_evaluations: int       # of the compression when it was computed


def _bilayer_lattice(Gs, lam_s, Gf, lam_f, h, L, H, grading: Grading | None = None):
    """The periodic bilayer, uniform or graded by ``grading`` (`builders.graded_bilayer`)."""
    if grading is None:
        return bilayer(int(L), int(H) - int(h), int(h), Material(Gs, lam_s), Material(Gf, lam_f),
                       periodic_x=True)
    return graded_bilayer(int(L), int(H), int(h), Material(Gs, lam_s), Material(Gf, lam_f), grading,
                          periodic_x=True)


def _wave_count(mode_y):
    """Number of waves of a periodic profile: half its sign changes around the cell."""
    s = np.sign(mode_y[np.abs(mode_y) > 1e-6 * np.abs(mode_y).max()])
    return int(np.count_nonzero(s != np.roll(s, 1)) // 2)


def compression_parameters(Gs, lam_s, Gf, lam_f, h, L, H, strain, *, force_tolerance=1e-6,
                           seed_amplitude=0.01, strain_step=0.01, grading: Grading | None = None) -> dict:
    """Everything that decides `compressed_bilayer`'s result (with its defaults): the key under
    which a caller caches it (a graded bilayer's grading in it, the uniform one's key as it was)."""
    if not (isinstance(strain, (int, float)) and 0 <= strain < 0.5):
        raise ValueError(f"compressive strain must be in [0, 0.5), got {strain!r}")
    return dict(Gs=Gs, lam_s=lam_s, Gf=Gf, lam_f=lam_f, h=int(h), L=int(L), H=int(H),
                strain=float(strain), force_tolerance=force_tolerance,
                seed_amplitude=seed_amplitude, strain_step=strain_step,
                protocol=COMPRESSION_PROTOCOL, **({"grading": asdict(grading)} if grading else {}))


def compressed_bilayer(Gs, lam_s, Gf, lam_f, h, L, H, strain, *,
                       progress: Callable[[str], None] | None = None, **options) -> CompressedBilayer:
    """The bilayer compressed to ``strain`` by minimisation; ``options``: ``force_tolerance``,
    ``seed_amplitude``, ``strain_step``, ``grading`` (`compression_parameters`; a graded bilayer
    is minimised by Newton, `wrinkle.check_minimiser`, the uniform one by LAMMPS's CG).

    Path: the flat state at 0.002 of strain past the lattice's onset (`critical_strain` of
    `BilayerCompression`) with the critical mode added (plus 1 % of a period-doubling component)
    at the amplitude, at least ``seed_amplitude``, that minimises the energy along it
    (`BilayerCompression.wrinkled_start`, as the wrinkle scene starts), then increments of at
    most ``strain_step``. Below onset the flat state is the answer.
    """
    p = compression_parameters(Gs, lam_s, Gf, lam_f, h, L, H, strain, **options)
    grading = options.get("grading")
    if strain == 0:
        lat = _bilayer_lattice(Gs, lam_s, Gf, lam_f, h, L, H, grading)
        return CompressedBilayer(lat.positions.copy(), float(L), 0.0, None, 0)
    say = progress or (lambda message: None)
    with BilayerCompression(Gs, lam_s, Gf, lam_f, h, L, H, force_tolerance=p["force_tolerance"],
                            min_style="cg" if grading is None else "newton", grading=grading) as cell:
        e_c, mode = cell.critical_strain()
        say(f"lattice onset strain {e_c:.5f}")
        cell.reset()
        if strain <= e_c:
            cell.compress_to(strain)
        else:
            first = min(strain, e_c + 0.002)
            direction = seed_imperfection(cell.lattice.positions, mode, 1.0, L,
                                          _wave_count(mode[cell.top, 1]), 0.01)
            n = max(1, int(math.ceil((strain - first) / p["strain_step"] - 1e-9)))
            for k, e in enumerate(np.linspace(first, strain, n + 1)):
                cell.compress_to(float(e), cell.wrinkled_start(first, direction, p["seed_amplitude"])
                                 if k == 0 else None)
                say(f"compressed to {e:.4f} ({cell.force_evaluations} force evaluations)")
        return CompressedBilayer(cell.positions(), cell.box_length(), float(strain), float(e_c),
                                 int(cell.force_evaluations))


#: the height above its lowest particle up to which the published input keeps the indenter's
#: particles, the least `cell_arc` keeps: an adhesive contact draws the surface up around it,
#: beyond the ``margin`` of `interacting_reach`, so an arc cut at that margin can have the surface
#: within rc of its end (`arc_remedy` names what to raise when it does)
PUBLISHED_ARC_REACH = 50.0


def _wanted_reach(rc, initial_gap, max_depth, arc_reach):
    """The arc's height before the cell caps it: ``arc_reach``, or more where the travel needs it."""
    return max(float(arc_reach), interacting_reach(rc, initial_gap, max_depth))


def cell_arc(R, rc, initial_gap, max_depth, box, center=(0.0, 0.0), arc_reach=PUBLISHED_ARC_REACH):
    """(reach, particles) of the indenter arc kept in a periodic cell of length ``box``: up to
    ``arc_reach`` above its lowest particle, or `interacting_reach` where the travel needs more;
    a ValueError if it does not fit.

    The kept arc must fit the cell with rc to spare (no solid atom may see both of its ends), i.e.
    at most box/2 - rc either side of the axis. A large cylinder pressed deep (R = 1000 to depth
    10 in a cell 303 long) reaches that first; the check at every step (the solid stays more than
    rc below the dropped part) then guards it."""
    reach = _wanted_reach(rc, initial_gap, max_depth, arc_reach)
    half = 0.5 * box - rc
    if 0 < half < R:
        reach = min(reach, R - math.sqrt(R * R - half * half))
    arc = indenter_arc(R, center, reach)
    width = float(arc[:, 0].max() - arc[:, 0].min())
    if width + 2 * rc > box:
        raise ValueError(
            f"the part of the indenter that can interact (R = {R:g}, width {width:.1f}) does "
            f"not fit the periodic cell of length {box:.1f}: need L (1 - strain) >= width + "
            f"2 rc = {width + 2 * rc:.1f}; lower R, max_depth or arc_reach, or widen L")
    return reach, arc


def arc_remedy(reach, rc, initial_gap, max_depth, box, arc_reach=PUBLISHED_ARC_REACH):
    """What widens the kept arc (of ``reach``, `cell_arc`'s) where the solid comes within rc of
    its end: a higher ``arc_reach``, unless the periodic cell of length ``box`` caps it."""
    if reach >= _wanted_reach(rc, initial_gap, max_depth, arc_reach):
        return f"raise arc_reach above {reach:g} (the height up to which the indenter arc is kept)"
    return f"the arc is as wide as the periodic cell of length {box:.1f} allows: widen L or lower R"


class PulloffSession(Closing):
    """One LAMMPS session: the compressed periodic bilayer and the rigid indenter above its crest.

    ``grading``: the bilayer's (`builders.Grading`, None: uniform), the one it was compressed with;
    a graded bilayer is relaxed by Newton only (`relax.check_min_style`)."""

    def __init__(self, compressed: CompressedBilayer, Gs, lam_s, Gf, lam_f, h, L, H, R, eps,
                 sigma, rc, *, initial_gap=6.0, max_depth=12.0, force_tolerance=1e-6,
                 neighbor_skin=1.0, min_style="cg", workdir=None, grading: Grading | None = None,
                 arc_reach=PUBLISHED_ARC_REACH):
        check_min_style(min_style, tied=grading is not None)   # before LAMMPS starts
        for name, v in (("R", R), ("eps", eps), ("sigma", sigma), ("rc", rc),
                        ("initial_gap", initial_gap), ("max_depth", max_depth), ("arc_reach", arc_reach),
                        ("force_tolerance", force_tolerance), ("neighbor_skin", neighbor_skin)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if R < MIN_RADIUS:
            raise ValueError(f"indenter radius R = {R:g} is too small for the lattice: "
                             f"need R >= {MIN_RADIUS:g} lattice spacings")
        if not rc > sigma:
            raise ValueError(f"cutoff rc = {rc:g} must exceed sigma = {sigma:g}")
        self.R, self.initial_gap, self.rc = float(R), float(initial_gap), float(rc)
        solid = _bilayer_lattice(Gs, lam_s, Gf, lam_f, h, L, H, grading)
        if compressed.positions.shape != solid.positions.shape:
            raise ValueError("the compressed state does not belong to this bilayer "
                             f"({compressed.positions.shape} positions, the bilayer has "
                             f"{solid.positions.shape})")
        box = compressed.box_length
        self.reference = solid.positions   # reference coordinates of the solid's atoms
        top = solid.groups["top"]
        self.surface = top[np.argsort(solid.positions[top, 0])]   # top row along reference x
        x = compressed.positions.copy()
        crest = self.surface[int(np.argmax(x[self.surface, 1]))]
        x[:, 0] = np.mod(x[:, 0] + 0.5 * box - x[crest, 0], box)
        self.x_axis = 0.5 * box
        self.period = box
        self.top0 = float(x[self.surface, 1].max())
        self.reach, arc = cell_arc(R, rc, initial_gap, max_depth, box,
                                   (self.x_axis, self.top0 + initial_gap + R), arc_reach)
        self.arc_top = float(arc[:, 1].max() - arc[:, 1].min())
        self.arc_remedy = arc_remedy(self.reach, rc, initial_gap, max_depth, box, arc_reach)
        n0 = solid.n_atoms
        self.n_solid = n0
        self.solid = np.arange(n0)
        self.indenter = np.arange(n0, n0 + len(arc))
        # rows that can come within rc + skin of the indenter (as in lattice.indent)
        rows = int(math.ceil(2.0 * (rc + neighbor_skin)))
        near = np.flatnonzero(solid.positions[:, 1] >= H - rows)
        groups = dict(solid.groups, indenter=self.indenter,
                      interacting=np.concatenate([near, self.indenter]))
        positions = np.vstack([x, arc])
        self.lattice = Lattice(positions=positions,
                               atom_type=np.concatenate([solid.atom_type, np.full(len(arc), 2)]),
                               bonds=solid.bonds, bond_type=solid.bond_type, bond_K=solid.bond_K,
                               elements=solid.elements, element_type=solid.element_type,
                               materials=solid.materials, box=((0.0, box), solid.box[1]),
                               periodic_x=True, groups=groups, element_area=solid.element_area,
                               ties=solid.ties)
        y_box = (float(positions[:, 1].min()) - 1.0, float(positions[:, 1].max()) + 1.0)
        # max_step 0.01: the stiff-film bilayer stalls CG at LAMMPS's default (lattice.wrinkle)
        self.session = LatticeSession(self.lattice, box=((0.0, box), y_box), workdir=workdir,
                                      min_style="cg", force_tolerance=force_tolerance,
                                      max_step=0.01,
                                      extra_setup=[f"pair_style lj/cut {rc:.15g}"])
        s = self.session
        s.commands(*indenter_pair_commands(eps, sigma, neighbor_skin))
        # the published set-up: the bottom row held in y only, so the periodic solid is free to
        # slide in x and every equilibrium has no lateral force on the indenter. A bottom atom
        # held in x would hold contact states with a lateral force through its own point
        # compliance, which depends on the bottom row's spacing, and the pull-off with it (the
        # flat cell uniform against graded, `tests/test_lattice_pulloff.py`). Before contact the
        # slide is a nearly neutral mode, which Newton's neutral-mode rule takes
        # (`newton_min.newton_minimize`).
        s.hold("bottom", x=False, y=True)
        self.indenter_fix = s.hold("indenter", x=True, y=True)
        self.indenter0 = arc.copy()
        self._lowest = int(np.argmin(arc[:, 1]))
        self.extra_evaluations = 0   # run 0 after scattering positions
        self.relaxation = IndenterRelaxation(s, near, indenter=self.indenter, pair=(eps, sigma, rc),
                                             min_style=min_style, box_length=box)

    @property
    def atoms(self):
        return self.lattice.n_atoms

    @property
    def box_length(self):
        (xlo, xhi), _ = self.session.box()
        return xhi - xlo

    @property
    def force_evaluations(self):
        return (self.session.force_evaluations + self.extra_evaluations
                + self.relaxation.evaluations)

    def positions(self):
        return self.session.positions()

    def set_positions(self, x):
        self.session.set_positions(x)
        self.extra_evaluations += 1

    def write_dump(self, path):
        """Append a frame of the current state to a LAMMPS text dump (`LatticeSession.write_dump`);
        one force evaluation."""
        self.session.write_dump(path)
        self.extra_evaluations += 1

    def depth(self, x):
        return float(self.indenter0[self._lowest, 1] - x[self.indenter[self._lowest], 1])

    def center(self, depth):
        return np.array([self.x_axis, self.top0 + self.initial_gap + self.R - depth])

    def contact_force(self):
        """P: the y force the solid exerts on the indenter at the last evaluation (> 0 pushes up)."""
        return float(self.session.held_force(self.indenter_fix)[1])

    def adhesion_energy(self):
        """The indenter-solid LJ energy at the last force evaluation (the only pair acting)."""
        return self.session.pair_energy()

    def solid_difference(self, a, b):
        """The solid's displacement from state b to state a: set_positions wraps x into the
        periodic cell, so an atom may have been wrapped in between (the block of lattice.indent
        is not periodic and takes the plain difference)."""
        d = a[self.solid] - b[self.solid]
        d[:, 0] -= self.period * np.round(d[:, 0] / self.period)
        return d

    def relax(self):
        """Minimise to the force tolerance (`lattice.relax.IndenterRelaxation`). Returns (force
        evaluations, iterations, max force, minimiser used)."""
        return self.relaxation()

    def close(self):
        self.session.close()
