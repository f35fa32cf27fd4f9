"""Energy minimisation of a lattice under a rigid adhesive indenter: the one relaxation of the depth
steps of `lattice.indent` (a block) and `lattice.pulloff` (a periodic bilayer).

``min_style="newton"``: Newton (`newton_min.newton_minimize`) with the Hessian of the full energy,
the lattice's own (`hessian.stiffness_matrix`) plus the indenter's L-J pairs. Only indenter-solid
pairs act (``pair_coeff 1 2``, `indent.indenter_pair_commands`) and the indenter is rigid and held,
so the pair energy is a sum over solid atoms of a function of that atom's position alone: its
Hessian in the solid's dofs is block diagonal, one 2x2 block per solid atom within reach, written
in closed form from the lj/cut law (`pair_hessian`; the forces and energies stay LAMMPS's, and a
test holds the blocks against differences of LAMMPS's forces). A descent past the end of a
stable branch (a snap) goes first by L-BFGS preconditioned with the factorised Hessian
(`newton_min.preconditioned_descent`: a solve per iterate instead of a factorisation), then Newton
checks its minimum. A path's corrector (``preconditioner``) goes first by the same L-BFGS
preconditioned with the last minimum's factorisation: the modified Newton method. Where Newton
does not reach a minimum in its budget, LAMMPS's CG goes on from Newton's last state (as below).

``min_style="cg"``: LAMMPS's CG (restarted by the engine while it stalls), restarted
``cg_restarts`` more times, then finished by FIRE.

Which to use. Both reach the same minima on a smooth branch (forces within the tolerance).
Newton needs orders of magnitude fewer force evaluations where the film is stiff (the pull-off
scenes: the Hessian carries the stiffness contrast that slows CG), CG can be faster in wall time
on a small soft block (a LAMMPS evaluation there costs less than a Newton iteration's Python and
SuperLU work): `reports/lattice-minimizers.md` and the pull-off cross-check's counts in the
report. Where several minima exist at one depth (the contact edge snapping site by site, coarse
depth steps), the two may land in different ones: Newton stays nearest the extrapolated start,
CG's line search may step over a barrier.

A graded lattice (hanging nodes tied to their masters, `lattice.ties`) never reaches LAMMPS's
minimisers, which cannot keep the ties: ``min_style="cg"`` is refused for it, and where Newton
finds no minimum L-BFGS in the reduced unknowns alternating with Newton (`newton_min.tied_fallback`)
goes on instead.

Either way a state already in equilibrium is not handed to a minimiser: from forces at round-off
CG's line search can take steps that invert an element. No unconverged state is returned: the last minimiser's
`MinimizationFailed` propagates.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .engine import LatticeSession, MinimizationFailed
from .newton_min import (load_tangent, newton_minimize, positive_definite_factor, preconditioned_descent,
                         tied_fallback)
from .ties import Reduction, has_ties

__all__ = ["MIN_STYLES", "NEWTON_ITERATIONS", "check_min_style", "pair_hessian",
           "IndenterRelaxation"]

#: minimisers of the depth steps
MIN_STYLES = ("newton", "cg")

#: Newton's iteration budget per depth step. A smooth step takes a handful; a wrinkle crest
#: snapping into contact takes tens, most of them after the snap: the stiff film's area terms
#: are so nonlinear that the quadratic model holds only for moves of about 1e-3, so Newton gets
#: room for the snap before CG (far more force evaluations for the same step) takes over.
NEWTON_ITERATIONS = 100

#: the modified Newton iterations of a corrector that reuses the last minimum's factorisation
#: (``preconditioner``) before Newton goes on with factorisations of its own
REUSE_ITERATIONS = 20


def check_min_style(min_style, tied=False):
    """ValueError unless `min_style` is one of MIN_STYLES, and "newton" on a tied (graded)
    lattice, whose hanging nodes LAMMPS's minimisers cannot keep tied."""
    if min_style not in MIN_STYLES:
        raise ValueError(f"min_style must be one of {MIN_STYLES}, got {min_style!r}")
    if tied and min_style != "newton":
        raise ValueError(f"min_style {min_style!r} is LAMMPS's, which cannot keep a graded "
                         f"lattice's hanging nodes tied: use 'newton'")


def pair_hessian(x, in_reach, indenter, eps, sigma, rc, box_length=None):
    r"""Sparse (2n, 2n) Hessian of the indenter-solid L-J energy at positions x: one 2x2 block per
    solid atom ``in_reach``, the sum over the ``indenter`` particles within rc of

    .. math::  V''(r)\, n n^T + V'(r)/r\, (I - n n^T),\qquad V = 4\epsilon((\sigma/r)^{12} - (\sigma/r)^6)

    (lj/cut as `indent.indenter_pair_commands` sets it: ``pair_modify shift`` moves the energy,
    not its derivatives; the force's jump at rc is not in the Hessian). ``box_length``: the
    indenter's images one period to either side count too (a periodic cell)."""
    from scipy.spatial import cKDTree

    solid = x[in_reach]
    particles = x[indenter]
    if box_length is not None:
        particles = np.vstack([particles + [shift, 0.0] for shift in (-box_length, 0.0, box_length)])
    near = cKDTree(solid).sparse_distance_matrix(cKDTree(particles), rc, output_type="coo_matrix")
    atom, particle = near.row, near.col
    d = solid[atom] - particles[particle]
    r2 = np.einsum("ij,ij->i", d, d)
    sr6 = (sigma * sigma / r2) ** 3
    dV_over_r = 24.0 * eps * (sr6 - 2.0 * sr6 * sr6) / r2            # V'(r) / r
    d2V = 24.0 * eps * (26.0 * sr6 * sr6 - 7.0 * sr6) / r2            # V''(r)
    nn = d[:, :, None] * d[:, None, :] / r2[:, None, None]
    pair = (d2V - dV_over_r)[:, None, None] * nn + dV_over_r[:, None, None] * np.eye(2)
    blocks = np.zeros((len(in_reach), 2, 2))
    np.add.at(blocks, atom, pair)
    dofs = 2 * np.asarray(in_reach)[:, None] + np.arange(2)
    rows = np.repeat(dofs[:, :, None], 2, axis=2)
    cols = np.repeat(dofs[:, None, :], 2, axis=1)
    n = 2 * len(x)
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n))


class IndenterRelaxation:
    """``relax()`` of an indentation session: ``self()`` -> (force evaluations, iterations, largest
    residual force, minimiser used). ``evaluations``: the force evaluations made here outside
    LAMMPS's minimiser (the equilibrium check, Newton's), which the session's
    own counter does not see; ``counts``: calls, Newton minima, CG fallbacks, FIRE fallbacks."""

    def __init__(self, session: LatticeSession, in_reach, *, indenter, pair, min_style="newton",
                 box_length=None, cg_restarts=0):
        self.tied = has_ties(session.lattice)
        check_min_style(min_style, self.tied)
        self.session, self.min_style = session, min_style
        self.in_reach, self.indenter = np.asarray(in_reach), np.asarray(indenter)
        self.pair = tuple(float(v) for v in pair)   # (eps, sigma, rc) of the indenter's lj/cut
        self.box_length, self.cg_restarts = box_length, int(cg_restarts)
        self.free = session.free_dofs() if min_style == "newton" else None
        self.reduction = Reduction(session.lattice, self.free) if self.tied else None
        self.ordered = False
        self.factor = None          # (positions, factorisation) of the last call's converged Newton run
        self.evaluations = 0
        self.counts = {"calls": 0, "newton": 0, "cg_fallbacks": 0, "fire_fallbacks": 0,
                       "lbfgs_fallbacks": 0, "factorizations": 0, "modified_newton": 0}

    def use_ordering(self, permutation):
        """List the free dofs in this fill-reducing permutation (of ``free``), in which every
        Newton Hessian is then factorised as it is assembled (set once, before the path: the
        pattern does not change). Without one, SuperLU's minimum degree for every matrix."""
        self.free, self.ordered = self.free[np.asarray(permutation)], True

    def _pair_hessian(self, x):
        return pair_hessian(x, self.in_reach, self.indenter, *self.pair, self.box_length), 0

    def factor_at(self, x):
        """The factorisation of the Hessian at the minimum ``x``, None where it is not positive
        definite (`newton_min.positive_definite_factor`): a corrector's preconditioner."""
        if self.free is None:
            return None
        lu, used = positive_definite_factor(self.session.lattice, x, self.free, self.box_length,
                                            self._pair_hessian, self.ordered)
        self.evaluations += used
        self.counts["factorizations"] += 1
        return lu

    def depth_tangent(self, x, factor=None):
        """dx/d(depth) at the equilibrium ``x`` (`newton_min.load_tangent`): the indenter moves
        down rigidly, so the load's derivative of an atom's force is minus its pair Hessian block
        times e_y. None for LAMMPS's minimisers (no Hessian) or where the Hessian is not positive
        definite. ``factor``: the Hessian's factorisation at x (:meth:`factor_at`), if made."""
        if self.free is None:
            return None
        K_pair = self._pair_hessian(x)[0]
        e_y = np.zeros(K_pair.shape[0])
        e_y[1::2] = 1.0
        self.counts["factorizations"] += factor is None
        return load_tangent(self.session.lattice, x, self.free, self.box_length, K_pair, -(K_pair @ e_y),
                            self.ordered, factor)

    def __call__(self, newton_iterations=NEWTON_ITERATIONS, fallback=True, shifts=True, descent=False,
                 preconditioner=None):
        """Relax from the session's positions. Returns (force evaluations, iterations, largest
        residual force, minimiser used: "none" (already in equilibrium), "newton" (a minimum:
        its Hessian positive definite), "newton+cg" / "newton+cg+fire" (Newton found none in
        ``newton_iterations``; LAMMPS's minimiser went on), "newton+lbfgs" (the same on a tied
        lattice, `newton_min.tied_fallback`), "cg" / "cg+fire"). With ``fallback=False`` a
        Newton run without a minimum raises `MinimizationFailed` instead (the session holds its
        last state), as does a tied lattice's L-BFGS that does not reach one. The residual is
        the largest component of the forces on the unknowns (T^T f on a tied lattice: a hanging
        node's own force is not zero at a tied equilibrium). ``shifts=False``: Newton fails at the
        first indefinite Hessian (`newton_min.newton_minimize`), for a path's corrector.

        ``descent=True``: from a state past the end of a stable branch (a snap), the preconditioned
        L-BFGS of `newton_min.preconditioned_descent` goes first, down to the force tolerance, and
        Newton then checks (and polishes) its minimum, the inertia included, even where the forces
        are already within the tolerance. A Newton descent through a snap refactorises at every
        iterate, and there are tens of them (the paths benchmark's ``lattice-*`` cases). Where
        Newton's check finds a saddle, it leaves it along the lowest mode and the L-BFGS descends
        again from there (`newton_min.newton_minimize`'s ``descend``).

        ``preconditioner`` (with ``shifts=False`` and ``fallback=False``: a path's corrector): the
        modified Newton method first, the same L-BFGS preconditioned with this factorisation (the
        last load's minimum's, :meth:`factor_at`; no new factorisation) for at most
        :data:`REUSE_ITERATIONS` iterations, failing at negative curvature along a step as Newton
        fails at an indefinite Hessian; Newton then checks its minimum (one factorisation, whose
        inertia certifies it and which is left in ``factor``, with the positions it was made at, for
        the next corrector) or goes on where it stopped. A corrector iterate costs a solve and a
        force evaluation instead of a factorisation (the ``lattice-*`` cases of the paths
        benchmark)."""
        if preconditioner is not None and (shifts or fallback):
            raise ValueError("a preconditioner is the fail-fast corrector's: shifts=False, fallback=False")
        s = self.session
        self.counts["calls"] += 1
        self.evaluations += 1
        self.factor = None
        forces = s.forces()
        residual = float(np.abs(forces if self.reduction is None
                                else self.reduction.force(forces)).max())
        if self.min_style == "cg":
            if residual <= s.force_tolerance:
                return 1, 0, residual, "none"
            evals, iters, residual, used = self._lammps()
            return 1 + evals, iters, residual, used
        before = None                      # the L-BFGS run before Newton, if any
        if descent:
            before = self._lbfgs()
        elif residual <= s.force_tolerance:
            return 1, 0, residual, "none"
        elif preconditioner is not None:
            before = self._lbfgs(max_iterations=REUSE_ITERATIONS, preconditioner=preconditioner, corrector=True)
            self.counts["modified_newton"] += before.iterations
            if before.negative_curvature_steps:
                raise MinimizationFailed(f"negative curvature along a corrector step (largest force "
                                         f"{before.max_force:.3g}): the stable branch has ended", before)
        stats = self._newton(newton_iterations, shifts, descent)
        if before is not None:
            stats.force_evaluations += before.force_evaluations
            stats.iterations += before.iterations
        if stats.converged:
            self.counts["newton"] += 1
            return 1 + stats.force_evaluations, stats.iterations, stats.max_force, "newton"
        if not fallback:
            raise MinimizationFailed(f"Newton found no minimum in {stats.iterations} iterations "
                                     f"(largest force {stats.max_force:.3g})", stats)
        if self.tied:
            self.counts["lbfgs_fallbacks"] += 1
            evaluations = self.evaluations
            more, lbfgs_evaluations, iterations = tied_fallback(
                s, s.lattice, self.free, self.box_length, s.force_tolerance,
                lambda: self._newton(NEWTON_ITERATIONS, shifts, descent))   # near a minimum: the full budget
            self.evaluations += lbfgs_evaluations
            if not more.converged:
                raise MinimizationFailed(f"neither Newton nor L-BFGS found a minimum of the tied "
                                         f"lattice (largest force {more.max_force:.3g})", more)
            return (1 + stats.force_evaluations + self.evaluations - evaluations,
                    stats.iterations + iterations, more.max_force, "newton+lbfgs")
        self.counts["cg_fallbacks"] += 1
        evals, iters, residual, used = self._lammps()
        return (1 + stats.force_evaluations + evals, stats.iterations + iters, residual,
                "newton+" + used)

    def _lbfgs(self, **options):
        """`newton_min.preconditioned_descent` from the session's positions down to the force
        tolerance (``options``: its own), its counts added here."""
        s = self.session
        stats = preconditioned_descent(s, s.lattice, self.free, self.box_length, s.force_tolerance,
                                       extra_hessian=self._pair_hessian, ordered=self.ordered, **options)
        self.evaluations += stats.force_evaluations
        self.counts["factorizations"] += stats.factorizations
        return stats

    def _newton(self, iterations, shifts, descent=False):
        """`newton_min.newton_minimize` from the session's positions, its counts added here; in a
        ``descent``, a saddle Newton leaves along its lowest mode is descended from by the
        L-BFGS (its ``descend``)."""
        s = self.session
        stats = newton_minimize(s, s.lattice, self.free, self.box_length, s.force_tolerance,
                                max_iterations=iterations, extra_hessian=self._pair_hessian,
                                ordered=self.ordered, shifts=shifts,
                                descend=self._lbfgs if descent else None)
        self.evaluations += stats.force_evaluations
        self.counts["factorizations"] += stats.factorizations
        if stats.converged:
            self.factor = (stats.factor_positions, stats.factor) if stats.factor is not None else None
        return stats

    def _lammps(self):
        """CG from the current state, restarted, then FIRE (LAMMPS counts these evaluations)."""
        s = self.session
        evals = iters = 0
        for attempt in range(self.cg_restarts + 2):
            fire = attempt == self.cg_restarts + 1
            if fire:
                self.counts["fire_fallbacks"] += 1
                s.commands("min_style fire")
            try:
                st = s.minimize(max_iterations=200000)
                return (evals + st.force_evaluations, iters + st.iterations, st.max_force,
                        "cg+fire" if fire else "cg")
            except MinimizationFailed as exc:
                evals += exc.stats.force_evaluations
                iters += exc.stats.iterations
                if fire:
                    raise
            finally:
                if fire:
                    s.commands("min_style cg")
