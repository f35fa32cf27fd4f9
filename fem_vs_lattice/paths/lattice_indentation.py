"""The lattice behind the path interface: a LAMMPS indentation session of `lattice.indent` (a
block) or `lattice.pulloff` (a periodic bilayer), load parameter = indenter depth.

The state is the (n, 2) array of all positions. A predictor moves the rigid indenter to the new
depth and extrapolates the solid along the branch (with the session's ``solid_difference``,
which unwraps a periodic cell). The corrector is the modified Newton method first: L-BFGS
preconditioned with the factorisation at the branch point the start was predicted from (the
``preconditioner`` of `lattice.relax.IndenterRelaxation`: a solve per iterate, no factorisation),
then Newton with the lattice's Hessian plus the indenter pairs' (without the relaxation's
fall-back, at most ``corrector_iterations``, failing at the first indefinite Hessian or negative
curvature along a modified Newton step: the stable branch has ended there), whose factorisation at
the minimum certifies it and preconditions the next corrector; the descent is the relaxation's
descent (``descent=True``: L-BFGS preconditioned with the factorised Hessian, then Newton with its
full budget, LAMMPS's CG and FIRE behind it, finished by Newton so that its minimum is checked).
Newton's minima are stable by construction: it stops only where the largest force is below the
tolerance *and* the factorised Hessian has no negative pivot.
"""
from __future__ import annotations

import math
import os

import numpy as np

from lattice.engine import LatticeError, MinimizationFailed

from fem_vs_lattice.paths.equilibrium import Equilibrium, NotConverged, SolverRefused, extrapolation_weights
from fem_vs_lattice.paths.measures import count_runs

__all__ = ["LatticeIndentation", "CORRECTOR_ITERATIONS"]

#: Newton iterations of a corrector run after its modified Newton steps: from there a step on a
#: smooth branch converges in a few; one that needs more is too long or crosses the end of the
#: branch, and the driver halves it instead. 6 and 12 give the same path on the graded JKR block;
#: on the small wrinkled cell, where Newton wanders along the pattern's nearly neutral phase before
#: contact, 6 makes 0.57 times the factorisations. On the pull-off cross-check 337 x 30 the
#: failing steps then bracket each fold more closely, so that its descents start nearer the fold:
#: its crests let go one at a time on retraction, as in the FEM, where at 12 they went two by two
#: (`lattice.newton_min.DESCENT_AGE`), at 1.8 times the wall time (the ``lattice-*`` cases of the
#: paths benchmark)
CORRECTOR_ITERATIONS = 6


#: the factorisations at minima a lattice path keeps for its correctors (`LatticeIndentation`):
#: the branch point's and those of the trials after it
KEPT_FACTORS = 3


#: the tangent predictor (`LatticeIndentation.predict`) is used only where no atom moves faster
#: than this many times the indenter: an atom held by the indenter follows it at a rate of about
#: one, a faster one follows a nearly neutral mode (the phase of a wrinkled cell's pattern), along
#: which the linearisation holds for no finite step (``lattice-pulloff-small`` of the paths
#: benchmark counts what the tangent costs there)
TANGENT_RATE_LIMIT = 1.5


def lattice_ordering(lattice, free, box_length=None):
    """The fill-reducing ordering of the lattice Hessian's ``free`` dofs (``box_length``: of a
    periodic cell) that puts fewer entries into the factors of the Hessian at the lattice's
    positions: the geometric nested dissection (`fem.ordering.nested_dissection`, a generic graph
    ordering written once in the project), returned as the permutation, or SuperLU's minimum
    degree, returned as None. One factorisation in each, once per path (the pattern does not
    change); the fill decides, not a timing, so every run and every MPI rank chooses alike.
    Dissection wins on the uniform JKR blocks and minimum degree on a graded lattice, whose coarse
    elements and ties the geometric cuts serve badly (the ``lattice-ordering-*`` cases of
    `fem_vs_lattice.studies.benchmarks.paths`); on a thin periodic cell either may win. The
    ordering sets the round-off, and where a snap's descent has two basins within reach the
    round-off can choose between them (the slow cross-check test of
    `tests/test_lattice_pulloff.py`). On a graded lattice the pattern is that of the
    reduced Hessian T^T K T (`lattice.ties.Reduction`), which Newton factorises."""
    import scipy.sparse as sp

    from fem.ordering import nested_dissection
    from lattice.hessian import stiffness_matrix
    from lattice.linalg import symmetric_lu
    from lattice.ties import Reduction

    x = lattice.positions
    K = Reduction(lattice, free).matrix(stiffness_matrix(lattice, x, box_length))
    # a small shift keeps the pivots off zero (a free slide of a periodic cell is a zero mode);
    # the fill of diagonal pivoting does not depend on the values
    K = (K + 1e-8 * float(np.abs(K.diagonal()).mean()) * sp.identity(K.shape[0], format="csc")).tocsc()
    perm = nested_dissection(K, x.reshape(-1, 2)[np.asarray(free) // 2])
    dissected = symmetric_lu(K[perm][:, perm].tocsc(), natural=True)[0].nnz
    minimum_degree = symmetric_lu(K)[0].nnz
    return perm if dissected < minimum_degree else None


class LatticeIndentation:
    """:class:`~fem_vs_lattice.paths.equilibrium.PathSolver` of a lattice indentation session.

    ``surface``: indices of the surface atoms (ordered along x); ``gap_function(points, centre,
    R) -> (gap, ...)`` and ``contact_edge_gap``: the shared contact definition (contact segments
    are the equilibria's ``signature``; ``contact_half_width(x, gap, edge, x_axis)`` adds
    ``contact_radius`` to the measures). ``keep_surfaces``: keep the surface row per equilibrium."""

    def __init__(self, session, surface, *, gap_function, contact_edge_gap, contact_half_width=None,
                 x_axis=None, keep_surfaces=True, corrector_iterations=CORRECTOR_ITERATIONS):
        self.session, self.surface = session, np.asarray(surface)
        self.gap_function, self.edge, self.half_width = gap_function, contact_edge_gap, contact_half_width
        self.x_axis = x_axis
        self.keep_surfaces = keep_surfaces
        self.corrector_iterations = int(corrector_iterations)
        self.relaxation = session.relaxation
        self._tangent = (None, None)          # (state, its depth tangent) of the last one-point branch
        self._plain = (None, None)            # (the last tangent start, the same without the tangent)
        self._base = None                     # the branch point the last prediction started from
        self._factors = []                    # (a minimum's state, its factorisation), the last few
        if self.relaxation.free is not None:
            perm = lattice_ordering(session.session.lattice, self.relaxation.free, self.relaxation.box_length)
            if perm is not None:
                self.relaxation.use_ordering(perm)

    def start(self):
        """The relaxed state at depth 0."""
        return self.equilibrate(0.0, self.session.positions(), descent=True)

    def equilibrate(self, load, guess, *, descent=False):
        s = self.session
        try:
            s.set_positions(guess)
        except LatticeError as exc:
            # a start LAMMPS refuses (an inverted element): the tangent predictor's start falls
            # back to the one without the tangent; any other is a step too long
            if self._plain[0] is not guess:
                raise NotConverged(f"the predicted start at depth {load:.6g} is not admissible: {exc}") from None
            s.set_positions(self._plain[1])
        try:
            if descent:
                evals, iters, residual, used = self.relaxation(descent=True)
                if used != "newton" and used != "none":
                    # LAMMPS's minimiser found the minimum: Newton checks (and polishes) it
                    more = self.relaxation(fallback=False)
                    iters += more[1]
            else:
                evals, iters, residual, used = self.relaxation(self.corrector_iterations, fallback=False,
                                                               shifts=False, preconditioner=self._base_factor())
        except MinimizationFailed as exc:
            raise NotConverged(str(exc)) from None
        x = s.positions()
        if self.relaxation.factor is not None and np.array_equal(self.relaxation.factor[0], x):
            # kept only where it was made at the positions read back (LAMMPS may wrap an atom
            # into a periodic cell): a resumed path makes it afresh from these, to the same bits
            self._keep_factor(x, self.relaxation.factor[1])
        if not self._clear_of_dropped_arc(x, load):
            message = (f"the solid rose to within rc of the part of the indenter arc that was not built, at "
                       f"depth {load:.4g}: {s.arc_remedy}")
            # a trial step there is only rejected; a descent (the branch has ended) stops the path
            raise (SolverRefused if descent else NotConverged)(message)
        return self.measure(x, load, iters, 0 if used != "none" else None)

    def _base_factor(self):
        """The factorisation at the branch point the corrector's start was predicted from: the
        one its Newton check left, else made afresh (after a jump, a resume), so that a path
        depends on its points alone and resumes from a checkpoint to the same path."""
        if self._base is None:
            return None
        for state, factor in self._factors:
            if state is self._base:
                return factor
        factor = self.relaxation.factor_at(self._base)
        self._keep_factor(self._base, factor)
        return factor

    def _keep_factor(self, state, factor):
        # a few: a rejected trial's minimum must not push out the branch point's
        self._factors = [(state, factor)] + self._factors[:KEPT_FACTORS - 1]

    def _clear_of_dropped_arc(self, x, load):
        """No solid atom within rc of the part of the indenter's circle that was not built: its
        pairs are missing from LAMMPS. The kept arc rises ``arc_top`` above its lowest point and
        the first dropped particle sits one spacing further along the circle; the distance is
        taken to the continuous circle beyond that angle (nearer than any dropped particle, so
        the check errs on the safe side), with the minimum image in a periodic cell."""
        s = self.session
        first = math.acos(max(-1.0, 1.0 - s.arc_top / s.R)) + 1.0 / s.R
        if first >= math.pi:
            return True
        d = x[s.solid] - s.center(load)
        if s.period is not None:
            d[:, 0] -= s.period * np.round(d[:, 0] / s.period)
        beyond = np.abs(np.arctan2(d[:, 0], -d[:, 1])) >= first
        to_circle = np.abs(np.hypot(d[:, 0], d[:, 1]) - s.R)
        to_end = np.hypot(np.abs(d[:, 0]) - s.R * math.sin(first), d[:, 1] + s.R * math.cos(first))
        return bool(np.where(beyond, to_circle, to_end).min() > s.rc)

    def measure(self, x, load, iterations=0, unstable=None):
        """The :class:`Equilibrium` of the session's current (relaxed) state ``x`` at ``load``."""
        s = self.session
        centre = s.center(load)
        xs = x[self.surface]
        gap = np.asarray(self.gap_function(xs, centre, s.R)[0])
        segments = count_runs(gap < self.edge)
        measures = dict(adhesion_energy=float(s.adhesion_energy()), min_gap=float(gap.min()),
                        contact_segments=segments, indenter_center=[float(c) for c in centre])
        if self.half_width is not None:
            measures["contact_radius"] = float(self.half_width(xs[:, 0], gap, self.edge, self.x_axis))
        if self.keep_surfaces:
            measures["surface"] = {"x": xs[:, 0].copy(), "y": xs[:, 1].copy()}
        return Equilibrium(load=float(load), state=x, energy=float(s.session.energy()),
                           force=float(s.contact_force()), unstable_directions=unstable,
                           iterations=int(iterations), measures=measures, signature=segments)

    def predict(self, load, branch):
        """The extrapolation along ``branch``; from a branch of one point (just after a jump) the
        tangent predictor: the solid moved by its rate of change with the depth there
        (`lattice.relax.IndenterRelaxation.depth_tangent`, once per point). With only the
        indenter moved, the atoms under it are pressed into its repulsive wall, whose pairs'
        tangential stiffness is negative: the corrector then meets an indefinite Hessian at its
        first iterate for any step above about 0.02. Not where the tangent moves an atom faster
        than :data:`TANGENT_RATE_LIMIT` times the indenter; where the tangent start inverts an
        element, `equilibrate` starts from the one without it."""
        s = self.session
        last = branch[-1]
        self._base = last.state
        x = last.state.copy()
        x[s.indenter, 1] = s.indenter0[:, 1] - load
        w = extrapolation_weights([e.load for e in branch], load)
        for wi, e in zip(w[:-1], branch[:-1]):
            x[s.solid] += wi * s.solid_difference(e.state, last.state)
        if len(branch) == 1:
            if self._tangent[0] is not last.state:
                # the corrector's preconditioner at this point serves the tangent too
                factor = self._base_factor()
                self._tangent = (last.state, None if factor is None else
                                 self.relaxation.depth_tangent(last.state, factor))
            if self._tangent[1] is not None and np.abs(self._tangent[1][s.solid]).max() <= TANGENT_RATE_LIMIT:
                plain = x.copy()
                x[s.solid] += (load - last.load) * self._tangent[1][s.solid]
                self._plain = (x, plain)
        return x

    def snapshot(self, dump_path):
        """A snapshot writer for :func:`fem_vs_lattice.paths.indentation.follow_indentation`: each
        headline state appended as a frame to the LAMMPS text dump ``dump_path`` (replaced if it
        exists); returns the frame's label."""
        if os.path.exists(dump_path):
            os.remove(dump_path)

        def write(equilibrium, label):
            self.session.set_positions(equilibrium.state)
            self.session.write_dump(dump_path)
            return f"{dump_path}#{label}"
        return write

    def counts(self):
        c = self.relaxation.counts
        return {"evaluations": int(self.session.force_evaluations), "factorizations": int(c["factorizations"]),
                "newton_minima": int(c["newton"]), "cg_fallbacks": int(c["cg_fallbacks"]),
                "fire_fallbacks": int(c["fire_fallbacks"]), "lbfgs_fallbacks": int(c["lbfgs_fallbacks"]),
                "modified_newton_iterations": int(c["modified_newton"])}
