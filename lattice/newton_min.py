"""Energy minimisation of a LAMMPS lattice by Newton's method with the lattice's own Hessian.

LAMMPS evaluates the energy and forces (one `run 0` per trial state: one force evaluation, counted);
the Hessian of the same energy is assembled in numpy (hessian.py, checked against LAMMPS by the
tests) and factorised by SuperLU. Where LAMMPS's CG needs thousands of force evaluations per
compression increment of a stiff-film bilayer (its convergence rate is set by the film/substrate
stiffness contrast), Newton needs a handful.

Negative curvature (the flat state past the wrinkling onset, a branch past period doubling; seen
in the inertia of the factorisation) is handled by shifting the Hessian, K + mu I, with mu raised
until the inertia shows it positive definite: along a negative mode the step then goes downhill.
The shift is continued as in Levenberg-Marquardt: after a shifted step the next iteration's
search starts from the last shift (SHIFT_GROWTH) without factorising the unshifted Hessian first
(past a snap it stays indefinite for several iterations, and that factorisation only confirmed
it). Below the first shift (FIRST_SHIFT), near a minimum (whose inertia decides convergence) and
near a saddle the unshifted Hessian is factorised again: a small continued shift would let
Newton's steps converge to a saddle whose negative eigenvalue is below the shift (seen: a
wrinkle's phase on the lattice, neutral but for its discreteness). A shifted step is not damped
again (below): its shift is above the damping's. The case ``lattice-jkr-graded-R90-200x100`` of
`fem_vs_lattice.studies.benchmarks.paths` measures these rules against factorising K at every
iterate.
No atom moves more than `max_move` in one step, and a step is accepted only if the energy does
not rise (backtracking). The result is a minimum: the
largest force component at or below the tolerance with a Hessian that is positive definite up to
round-off (see NEUTRAL): that of the last iterate or, where a full step of an unshifted positive
definite Hessian reached the tolerance, that of the iterate before it (the step is then below the
tolerance's reach and one factorisation fewer is needed, as in the FEM's Newton).
Anything else returns None and the caller falls back to LAMMPS's own minimiser.

On several MPI ranks (`mpi_world`) every rank runs this loop and every force evaluation is
collective, so every rank must take the same branches. LAMMPS's energies and gathered forces are
the same on every rank; what numpy, SuperLU and ARPACK compute here is each rank's own (ARPACK
starts from a random vector; a sum may round differently). So everything computed here that
steers the loop or moves the atoms is rank 0's, broadcast (`mpi_world`): the inertia counts
(`linalg.symmetric_lu`), the Hessian's scale (`_scale`), the steps (`_solve`) and the mode of a
saddle.

A graded lattice is minimised in its reduced unknowns q (`ties`): positions x = x0 + T dq keep
every hanging node on its masters' interpolation, the forces are T^T f and the Hessian T^T K T.
On a lattice without ties T selects the free dofs and nothing changes. LAMMPS's minimisers cannot
keep the ties; where Newton finds no minimum of a tied lattice, `tied_fallback` stands in for
LAMMPS's CG: `lbfgs_minimize` (scipy's L-BFGS in the same reduced unknowns, on LAMMPS's energy
and forces) alternating with Newton.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import minimize

from . import mpi_world
from .engine import LatticeError
from .hessian import stiffness_matrix
from .linalg import symmetric_lu
from .ties import Reduction, tie_positions


#: eigenvalues above -NEUTRAL x (mean |diagonal| of the Hessian) count as zero at a minimum
NEUTRAL = 1e-10


#: the round-off test of a negative eigenvalue (NEUTRAL) is made only where the largest force is
#: below this multiple of the tolerance, or below SADDLE_FORCE, where a saddle would be left along
#: its lowest mode: one more factorisation, worth it only near an equilibrium. Along a neutral
#: mode (the wrinkles' phase) the energy falls in round-off only, and that descent finds nothing
NEUTRAL_CHECK = 100.0

#: the shift (times the mean |diagonal| of the Hessian) that damps a step moving an atom more
#: than ``max_move``: one more factorisation, then the step is scaled to ``max_move``
DAMPING = 1e-7

#: the Levenberg-Marquardt shift grows by this factor until the shifted Hessian is positive
#: definite (each try is a factorisation); the next iteration starts at the last shift where that
#: had to grow from a smaller one, else one growth below it.
#: A larger factor reaches a positive definite shift in fewer tries, at the price of a step
#: that is a little shorter than the smallest sufficient shift would give
SHIFT_GROWTH = 10.0

#: the first Levenberg-Marquardt shift (times the mean |diagonal| of the Hessian); below it the
#: shift is not continued (module docstring)
FIRST_SHIFT = 1e-3

#: below this largest force component a state with negative curvature is treated as a saddle
SADDLE_FORCE = 1e-3

#: alternations of L-BFGS and Newton behind a failed Newton on a tied lattice (`tied_fallback`)
TIED_ROUNDS = 4

#: round-off of the total energy relative to its gross size (`energy_roundoff`)
ENERGY_ROUNDOFF = 1e-12


def energy_roundoff(lattice):
    """How far the total energy may rise in round-off: :data:`ENERGY_ROUNDOFF` times its gross
    size, the sum of G A0 over the elements. Each element's improper term carries -G A0 and its
    springs +G A0 at rest, which cancel to W(F) A0, so LAMMPS's sum rounds at the size of the
    terms, not of the net energy, which a relaxed block holds orders of magnitude below it; a
    bound on the net energy refuses full Newton steps near a minimum (the graded JKR case of
    `fem_vs_lattice.studies.benchmarks.graded`, reports/data/graded-lattice.json)."""
    G = np.array([m.G for m in lattice.materials])[lattice.element_type - 1]
    return ENERGY_ROUNDOFF * float(np.sum(G * lattice.type_area[lattice.element_type - 1]))


def _descend_along_lowest_mode(K, x, reduction, energy, evaluate, ordered=False, max_doublings=16):
    """From a near-saddle x, move along the eigenvector of K's lowest eigenvalue (shift-invert
    about a shift below the spectrum) towards the energy minimum along it: doubling from 1e-3
    (largest atom move) while the energy falls. Returns ((x, energy, forces), factorisations made),
    with None for the triple if the energy does not fall either way. The eigenvector is rank 0's (module
    docstring), from a fixed start vector so that a run repeats itself, with the sign of its
    projection on that vector. K is the Hessian in the unknowns of `reduction` (`ties.Reduction`);
    the shift is `_shift_below_spectrum`'s."""
    lu, mu, tries = _shift_below_spectrum(K, ordered, _scale(K))
    if lu is None:
        return None, tries
    inverse = spla.LinearOperator(K.shape, matvec=lu.solve, dtype=float)
    v0 = start_vector(K.shape[0])
    _, vec = spla.eigsh(K, k=1, sigma=-mu, which="LM", OPinv=inverse, v0=v0)
    phi = vec[:, 0] / np.abs(vec[:, 0]).max()
    phi = mpi_world.bcast_array(-phi if phi @ v0 < 0 else phi)

    def at(t):
        trial = x + reduction.expand(t * phi).reshape(x.shape)
        return trial, *evaluate(trial)

    best = (x, energy, None)
    for sign in (1.0, -1.0):
        t = 1e-3 * sign
        candidate = at(t)
        if candidate[1] >= energy:
            continue
        for _ in range(max_doublings):
            nxt = at(2 * t)
            if nxt[1] >= candidate[1]:
                break
            t, candidate = 2 * t, nxt
        if candidate[1] < best[1]:
            best = candidate
        break
    return (None if best[2] is None else best), tries


class _Energy:
    """Energy and reduced forces (T^T f) of the session at positions x, one counted force evaluation
    each (``count``); an inverted element has no energy (inf, None)."""

    def __init__(self, session, reduction):
        self.session, self.reduction, self.count = session, reduction, 0

    def __call__(self, x):
        self.count += 1
        try:
            self.session.set_positions(x)
        except LatticeError:
            return np.inf, None
        return float(self.session.lmp.get_thermo("pe")), self.reduction.force(self.session.last_forces())


def _reduced_hessian(lattice, x, box_length, extra_hessian, reduction):
    """(T^T (K + K_extra) T, the force evaluations ``extra_hessian`` made) at x."""
    K, used = stiffness_matrix(lattice, x, box_length), 0
    if extra_hessian is not None:
        K_extra, used = extra_hessian(x)
        K = K + K_extra
    return reduction.matrix(K), used


@dataclass
class NewtonStats:
    converged: bool
    iterations: int
    force_evaluations: int
    factorizations: int
    max_force: float
    negative_curvature_steps: int
    #: a converged Newton run's unshifted factorisation at its minimum, without a negative pivot,
    #: which a corrector at the next load may reuse (`preconditioned_descent`'s
    #: ``preconditioner``); None otherwise (also where the minimum was reached by a clean step,
    #: whose factorisation was at the iterate before it)
    factor: object = field(default=None, repr=False)
    #: the positions ``factor`` was made at (the minimum's), None with it
    factor_positions: object = field(default=None, repr=False)


def start_vector(n):
    """ARPACK's start vector for an n-dof eigenproblem: fixed (ARPACK's own is drawn afresh for
    every call, so the mode, and a run's path through its branches, would differ between runs)."""
    return np.random.default_rng(0).uniform(-1.0, 1.0, n)


def _solve(lu, r):
    """The factorised system's solution for r, rank 0's on every rank (a step that moves atoms)."""
    return mpi_world.bcast_array(lu.solve(r))


def positive_definite_factor(lattice, x, free, box_length, extra_hessian=None, ordered=False):
    """(the factorisation of the Hessian at x in the unknowns ``free``, or None where it has a
    negative pivot; the force evaluations ``extra_hessian`` made): the preconditioner of a
    corrector from the minimum x (`preconditioned_descent`)."""
    K, used = _reduced_hessian(lattice, x, box_length, extra_hessian, Reduction(lattice, free))
    lu, n_negative = symmetric_lu(K, ordered)
    return (lu if n_negative == 0 else None), used


def _scale(K):
    """Mean |diagonal| of K, rank 0's on every rank: the shifts are multiples of it and are
    compared with multiples of it, so a rounding difference could end a loop on one rank only."""
    return mpi_world.bcast_object(float(np.abs(K.diagonal()).mean()))


def load_tangent(lattice, x, free, box_length, extra_hessian, load_force, ordered=False, factor=None):
    """dx/dload at the equilibrium ``x`` (one factorisation, none where ``factor``, K's positive
    definite factorisation at x, is given): the solution of K dx = ``load_force``
    (the load's derivative of the forces at fixed positions, (2n,)) in the unknowns ``free`` (a
    graded lattice's hanging nodes following their masters), K the lattice's Hessian plus
    ``extra_hessian`` (a sparse (2n, 2n) matrix); dx is (n, 2) and None where K is not positive
    definite (no stable equilibrium to move along). The Euler predictor of a path."""
    reduction = Reduction(lattice, free)
    if factor is None:
        K = reduction.matrix(stiffness_matrix(lattice, x, box_length) + extra_hessian)
        factor, n_negative = symmetric_lu(K, ordered)
        if n_negative != 0:
            return None
    return reduction.expand(_solve(factor, reduction.force(load_force))).reshape(x.shape)


def newton_minimize(session, lattice, free, box_length, force_tolerance, max_iterations=25,
                    max_backtracks=8, max_move=0.2, extra_hessian=None, ordered=False, shifts=True,
                    descend=None):
    """Minimise the energy of `session` (a LatticeSession holding `lattice`) over the dofs `free`
    (indices into the (2n,) position vector; the others stay where they are, but for hanging
    nodes, which follow their masters and must not be listed) from its current positions, the
    hanging nodes first put on their masters' interpolation. Returns NewtonStats; not
    ``converged`` (the session then holds the last accepted state) when no shift makes the
    Hessian positive definite, the backtracking finds no descent, or the iterations run out.
    A converged state is a minimum up to neutral modes: a negative eigenvalue within NEUTRAL of
    zero, or one along which a move of 1e-3 lowers the energy neither way
    (`_descend_along_lowest_mode`), is taken as neutral.

    ``extra_hessian(x) -> (sparse (2n, 2n) matrix, force evaluations it made)``: the Hessian of
    the energy terms LAMMPS adds to the lattice's own (an indenter's pair interaction,
    `lattice.relax.pair_hessian`); it must leave the session at x with its forces evaluated.
    Its evaluations are counted in the stats. ``ordered``: ``free`` lists the dofs in a
    fill-reducing order, which every Hessian is factorised in (`linalg.symmetric_lu`).
    ``shifts=False``: a corrector that fails fast, not converged at the first iterate with negative
    curvature instead of shifting or leaving a saddle: on the way from a predicted start to the
    stable equilibrium near it the Hessian is positive definite, and an indefinite one means the
    stable branch has ended there (the caller shortens the step or descends).

    ``descend()`` (optional): the descent that goes on from the session's positions where Newton
    has left a saddle along its lowest mode, before Newton resumes from where it stopped (a
    path's descent passes `preconditioned_descent`). Along a weakly unstable mode (on the
    paper's graded pull-off cell a few 1e-8 of the mean diagonal) the forces stay small over
    moves of several units and Newton's shifted steps, a factorisation each, crawl down it,
    where L-BFGS's steps cost a solve each (counted on the flat saddle past onset by
    `tests/test_lattice_wrinkle.py::test_newton_leaves_the_flat_saddle_past_onset_for_the_wrinkled_minimum`)."""
    hessian_evaluations = factorizations = bends = 0
    reduction = Reduction(lattice, free)
    roundoff = energy_roundoff(lattice)
    evaluate = _Energy(session, reduction)

    def stats(converged, iteration, fmax, factor=None, at=None):
        return NewtonStats(converged, iteration, evaluate.count + hessian_evaluations, factorizations,
                           fmax, bends, factor, at)

    x = tie_positions(lattice, session.positions(), box_length)
    shift = None
    shifted = False          # the last step was shifted (its Hessian was not positive definite)
    energy, r = evaluate(x)
    clean_step = False       # the last step was a full Newton step of a positive definite Hessian
    for iteration in range(max_iterations):
        fmax = float(np.abs(r).max())
        if fmax <= force_tolerance and clean_step:
            # converged by a full step of an unshifted, positive definite Hessian: its inertia,
            # at the last-but-one iterate, is the minimum's (the step was below the tolerance's
            # reach), as the FEM's Newton takes it; no factorisation more
            return stats(True, iteration, fmax)
        K, used = _reduced_hessian(lattice, x, box_length, extra_hessian, reduction)
        hessian_evaluations += used
        scale = _scale(K)
        # the shift's continuation (docstring): after a shifted step, no unshifted factorisation
        continued = (shifted and shift >= FIRST_SHIFT * scale and fmax >= SADDLE_FORCE
                     and fmax > NEUTRAL_CHECK * force_tolerance)
        n_negative = 0
        if not continued:
            lu, n_negative = symmetric_lu(K, ordered)
            factorizations += 1
        definite = not continued and n_negative == 0
        if n_negative != 0 and (fmax <= NEUTRAL_CHECK * force_tolerance
                               or fmax < SADDLE_FORCE):
            # a negative eigenvalue within round-off of zero: the wrinkles' phase along the
            # periodic cell, neutral but for the lattice's discreteness (seen: -3e-12 with a
            # mean diagonal of 350); a real soft mode is orders of magnitude stiffer. Only
            # looked at near an equilibrium (NEUTRAL_CHECK): further away the shifted step below
            # goes downhill along such a mode as well
            if symmetric_lu(K + NEUTRAL * scale * sp.identity(K.shape[0], format="csc"), ordered)[1] == 0:
                n_negative = 0
            factorizations += 1
        if fmax <= force_tolerance and n_negative == 0:
            return stats(True, iteration, fmax, *((lu, x) if definite else ()))
        mu = 0.0
        if n_negative and not shifts:
            return stats(False, iteration, fmax)
        if n_negative and fmax < SADDLE_FORCE:
            # near an unstable equilibrium (the wrinkles past period doubling, seen 8 -> 4 waves):
            # shifted steps are tiny there; leave it along the most negative mode instead
            moved, tries = _descend_along_lowest_mode(K, x, reduction, energy, evaluate, ordered)
            factorizations += tries
            if moved is not None:
                bends += 1
                x, energy, r = moved
                if descend is not None:
                    session.set_positions(x)
                    descend()
                    x = tie_positions(lattice, session.positions(), box_length)
                    energy, r = evaluate(x)
                clean_step = False   # the new state's own Hessian must show it is a minimum
                continue
            # the energy falls neither way along the mode: it is neutral at the energy's
            # resolution (a graded cell's wrinkle phase, a few 1e-10 of the mean diagonal, above
            # NEUTRAL), and the Newton step below, damped along it, goes on
            n_negative = 0
        if n_negative or continued:
            # shift K by mu I until it is positive definite (inertia): a Levenberg-Marquardt step,
            # which goes downhill along the negative modes (their component is r.phi / (lam + mu))
            bends += 1
            mu = FIRST_SHIFT * scale if shift is None else shift
            eye = sp.identity(K.shape[0], format="csc")
            grew = False
            while True:
                lu, n_negative = symmetric_lu(K + mu * eye, ordered)
                factorizations += 1
                if n_negative == 0:
                    break
                mu *= SHIFT_GROWTH
                grew = True
                if mu > 1e3 * scale:
                    return stats(False, iteration, fmax)
            # the next search starts at this shift if it had to grow (one growth less failed),
            # else one growth below it
            shift = mu if grew else mu / SHIFT_GROWTH
        shifted = mu > 0.0
        step = _solve(lu, r)
        if np.abs(step).max() < 1e-12:  # a saddle with no force off it: Newton stays there
            return stats(False, iteration, fmax)
        # a nearly singular direction (the wrinkles' phase along a periodic cell, neutral but for
        # the lattice's discreteness) makes the step huge along it. Damp it with a shift that
        # leaves the stiffer modes' Newton steps nearly as they are, until no atom moves more
        # than max_move (scaling the whole step down instead stalls Newton near convergence)
        damping = DAMPING * scale
        damped = np.abs(step).max() > max_move and mu < damping   # a larger shift damps already
        if damped:
            lu, n_shifted = symmetric_lu(K + (mu + damping) * sp.identity(K.shape[0], format="csc"), ordered)
            factorizations += 1
            if n_shifted == 0:
                step = _solve(lu, r)
        alpha = min(1.0, max_move / float(np.abs(step).max()))
        clean_step = mu == 0.0 and n_negative == 0 and alpha == 1.0 and not damped
        for _ in range(max_backtracks):
            trial = x + reduction.expand(alpha * step).reshape(x.shape)
            e_trial, r_trial = evaluate(trial)
            # round-off of the total energy: accept a rise below it when the force falls
            if e_trial <= energy + max(roundoff, ENERGY_ROUNDOFF * abs(energy)) and (
                    e_trial < energy or np.abs(r_trial).max() < fmax):
                break
            alpha *= 0.25
            clean_step = False
        else:
            session.set_positions(x)
            return stats(False, iteration, fmax)
        x, energy, r = trial, e_trial, r_trial
    return stats(False, max_iterations, float(np.abs(r).max()))


#: L-BFGS's memory (curvature pairs) in `preconditioned_descent`
DESCENT_MEMORY = 10

#: the iterations of one `preconditioned_descent` at most. A wrinkle crest snapping into contact
#: (or out of it) on the 337 x 30 cross-check cell takes 700-900; where L-BFGS stopped at 500, Newton
#: and then LAMMPS's CG (10,000-45,000 iterations, twice as many force evaluations) went on, and
#: those four descents were most of the path's cost (case ``lattice-pulloff-337x30`` of the paths
#: benchmark)
DESCENT_ITERATIONS = 5000

#: the largest atom move of one `preconditioned_descent` step. A descent should end in the basin
#: it falls into, as a quasi-static snap does; longer steps pass over shallow minima and merge
#: site snaps that a path at the smallest depth step shows one by one. The lattice JKR cases of the
#: paths benchmark (reports/data/paths-benchmark.json) measure it against the Newton descent:
#: equal pull-offs, jump tables equal but for intermediate states that lose stability at the next
#: depth step
DESCENT_MAX_MOVE = 0.05

#: `preconditioned_descent` refactorises its preconditioner after this many successive iterations
#: whose step the line search had to cut: the Hessian it was factorised at no longer models the
#: energy
DESCENT_REFRESH = 3

#: `preconditioned_descent` refactorises a shifted preconditioner (an indefinite Hessian's) after
#: this many iterations. A snap moves the state far from where it was factorised (past the fold);
#: steps preconditioned by that Hessian long after cross the barrier into the next basin, where a
#: quasi-static snap stops in the first one it reaches. An unshifted one (the Hessian positive
#: definite: in a basin) is kept until the line search keeps cutting its steps. Where a crest's
#: release has two basins within reach, the L-BFGS steps can still pass the nearer one, of 0.01
#: as well as 0.05 at most: from a start a little past the fold of the pull-off cross-check
#: 337 x 30 (the paths benchmark's ``lattice-pulloff-337x30``) they go from 4 contacts to 2, where
#: slower descents (Newton's, or steepest descent refactorised at every step, both finished by
#: LAMMPS's CG) stop at 3; from the starts the default corrector budget brackets
#: (`fem_vs_lattice.paths.lattice_indentation.CORRECTOR_ITERATIONS`) they stop at 3, as the FEM does
DESCENT_AGE = 10


def _shift_below_spectrum(K, ordered, scale):
    """(lu, mu, factorisations) of K + mu I for the smallest mu among the decades of
    `_positive_definite_shift`'s shift, down to NEUTRAL x scale, at which the inertia still shows
    it positive definite: mu within a factor SHIFT_GROWTH above minus K's lowest eigenvalue
    (Sylvester's spectrum slicing). Shift-invert Lanczos about -mu separates the lowest eigenvalue
    from the next by the ratio of their distances to -mu, which sets Lanczos's rate: for a weak
    mode (lowest eigenvalue -6e-9 x scale, the next +2e-8) and mu = FIRST_SHIFT x scale that
    ratio is 1 + 3e-5; a decade above the eigenvalue it is about 4. One factorisation per decade.
    lu None where no shift up to 1e3 x scale is positive definite."""
    lu, mu, tries = _positive_definite_shift(K, ordered, scale, unshifted=False)
    eye = sp.identity(K.shape[0], format="csc")
    while lu is not None and mu / SHIFT_GROWTH >= NEUTRAL * scale:
        smaller, n_negative = symmetric_lu(K + (mu / SHIFT_GROWTH) * eye, ordered)
        tries += 1
        if n_negative != 0:
            break
        lu, mu = smaller, mu / SHIFT_GROWTH
    return lu, mu, tries


def _positive_definite_shift(K, ordered, scale, unshifted=True):
    """(lu, mu, factorisations) of K + mu I with the smallest mu of 0, FIRST_SHIFT x scale,
    x SHIFT_GROWTH ... that is positive definite (inertia); lu None where even 1e3 x scale is not.
    ``unshifted=False`` starts at FIRST_SHIFT x scale: K is known to be indefinite."""
    eye = sp.identity(K.shape[0], format="csc")
    mu, tries = (0.0 if unshifted else FIRST_SHIFT * scale), 0
    while mu <= 1e3 * scale:
        lu, n_negative = symmetric_lu(K + mu * eye if mu else K, ordered)
        tries += 1
        if n_negative == 0:
            return lu, mu, tries
        mu = FIRST_SHIFT * scale if mu == 0.0 else mu * SHIFT_GROWTH
    return None, mu, tries


def preconditioned_descent(session, lattice, free, box_length, handoff,
                           extra_hessian=None, ordered=False, max_iterations=DESCENT_ITERATIONS,
                           max_move=DESCENT_MAX_MOVE, max_backtracks=12, preconditioner=None,
                           corrector=False):
    """Descend from the session's positions (past the end of a stable branch: a snap) towards the
    minimum below, by L-BFGS preconditioned with the factorised Hessian (Nocedal and Wright,
    Alg. 7.4, with H0 = (K + mu I)^-1, mu the smallest positive definite shift of
    `_positive_definite_shift`), in the unknowns ``free`` as `newton_minimize` takes them.
    Stops where the largest force is at or below ``handoff`` (Newton then converges in a few
    iterations and checks the minimum's inertia) and returns NewtonStats (``converged``: it got
    there). Each iteration is one solve with the factorisation and one force evaluation (more if
    the Armijo backtracking cuts the step); the preconditioner is refactorised at the current
    iterate after DESCENT_REFRESH successive iterations whose step the line search had to cut,
    and a shifted one after DESCENT_AGE iterations.

    Why: a Newton descent through a snap refactorises at every iterate (two or three
    factorisations each, with the shift search), and the snap takes tens of iterates, while a
    solve with a factorisation costs a small part of the factorisation (the paths benchmark's
    ``lattice-*`` cases count both ways). No atom moves more than ``max_move`` in one step
    (DESCENT_MAX_MOVE); the Armijo backtracking takes the minimiser of the quadratic through the
    energy, its slope and the trial (Nocedal and Wright, Sec. 3.5), within [0.1, 0.5] of the
    trial step. The start need not be stable; the preconditioner is K's smallest positive
    definite shift there.

    As a corrector (the modified Newton method with L-BFGS updates): ``preconditioner``, a
    positive definite factorisation to start from instead (a converged Newton run's
    `NewtonStats.factor` at the last load), and ``corrector=True``: stop, not converged, at the
    first step along which the energy's curvature (s . y) is negative (``negative_curvature_steps``
    1: the fail-fast rule of `newton_minimize` with ``shifts=False``, seen along the steps taken)
    or that moves an atom more than ``max_move`` (a nearly neutral mode, the phase of a wrinkled
    cell's pattern, which the stale factorisation cannot resolve and Newton damps)."""
    hessian_evaluations = factorizations = 0
    reduction = Reduction(lattice, free)
    roundoff = energy_roundoff(lattice)
    evaluate = _Energy(session, reduction)

    def precondition(x):
        nonlocal hessian_evaluations, factorizations
        K, used = _reduced_hessian(lattice, x, box_length, extra_hessian, reduction)
        hessian_evaluations += used
        lu, mu, tries = _positive_definite_shift(K, ordered, _scale(K))
        factorizations += tries
        return lu, mu > 0.0

    def stats(converged, iteration, fmax, negative_curvature=0):
        return NewtonStats(converged, iteration, evaluate.count + hessian_evaluations, factorizations, fmax,
                           negative_curvature)

    x = tie_positions(lattice, session.positions(), box_length)
    energy, r = evaluate(x)
    fmax = float(np.abs(r).max())
    if fmax <= handoff:
        return stats(True, 0, fmax)
    lu, shifted = (preconditioner, False) if preconditioner is not None else precondition(x)
    if lu is None:
        return stats(False, 0, fmax)
    pairs = []                                     # (s, y, 1 / y.s), oldest first
    cut = 0                                        # successive iterations whose step was cut
    age = 0                                        # iterations since the last factorisation
    for iteration in range(max_iterations):
        if fmax <= handoff:
            return stats(True, iteration, fmax)
        if cut >= DESCENT_REFRESH or (shifted and age >= DESCENT_AGE):
            lu, shifted = precondition(x)
            if lu is None:
                break
            pairs, cut, age = [], 0, 0
        age += 1
        # two-loop recursion on the gradient g = -r
        q = -r.copy()
        alphas = []
        for s_i, y_i, rho in reversed(pairs):
            a = rho * (s_i @ q)
            alphas.append(a)
            q -= a * y_i
        z = _solve(lu, q)
        for (s_i, y_i, rho), a in zip(pairs, reversed(alphas)):
            z += s_i * (a - rho * (y_i @ z))
        d = -z
        slope = -(r @ d)                            # g . d
        if not slope < 0.0:                         # not downhill: forget the curvature pairs
            pairs = []
            d = _solve(lu, r)
            slope = -(r @ d)
        move = reduction.expand(d).reshape(x.shape)
        alpha = full = min(1.0, max_move / max(float(np.abs(move).max()), 1e-300))
        if corrector and full < 1.0:
            return stats(False, iteration, fmax)
        for _ in range(max_backtracks):
            trial = x + alpha * move
            e_trial, r_trial = evaluate(trial)
            if e_trial <= energy + 1e-4 * alpha * slope + roundoff:
                break
            # the minimiser of the quadratic through the energy, its slope at 0 and the trial,
            # kept within [0.1, 0.5] of the trial step (Nocedal and Wright, Sec. 3.5)
            curvature = e_trial - energy - slope * alpha if np.isfinite(e_trial) else np.inf
            alpha = float(np.clip(-slope * alpha * alpha / (2.0 * curvature), 0.1 * alpha, 0.5 * alpha))
        else:
            session.set_positions(x)
            break
        cut = cut + 1 if alpha < full else 0
        s_step, y_step = alpha * d, r - r_trial     # y = g_new - g_old
        sy = float(s_step @ y_step)
        if corrector and sy < 0.0:
            return stats(False, iteration + 1, float(np.abs(r_trial).max()), 1)
        if sy > 1e-12 * float(np.linalg.norm(s_step) * np.linalg.norm(y_step)):
            pairs.append((s_step, y_step, 1.0 / sy))
            if len(pairs) > DESCENT_MEMORY:
                pairs.pop(0)
        x, energy, r = trial, e_trial, r_trial
        fmax = float(np.abs(r).max())
    return stats(fmax <= handoff, iteration, fmax)


def lbfgs_minimize(session, lattice, free, box_length, force_tolerance, max_iterations=20000,
                   restarts=5):
    """Minimise as `newton_minimize` does (same unknowns `free`, hanging nodes tied) by L-BFGS:
    the fallback of a tied lattice, where LAMMPS's CG cannot go. A gradient method needs no
    Hessian and so also passes where Newton's shifted steps stall (a near-neutral mode at a
    branch's end). Stops at the force tolerance on the largest reduced force component (scipy's
    gtol is on the largest gradient component) or when the line search finds no more descent:
    energy differences drowned in round-off, which a fresh start (new curvature memory) often
    gets past, as the engine restarts CG, so up to `restarts` restarts while the largest force
    keeps falling. Like LAMMPS's CG it can stall on a stiff-film bilayer (seen: largest force
    2e-5 against a tolerance of 1e-7, Gf/Gs = 100). Returns NewtonStats (no factorisations)."""
    reduction = Reduction(lattice, free)
    evaluations = iterations = 0
    best = np.inf
    for _ in range(restarts + 1):
        x0 = tie_positions(lattice, session.positions(), box_length)
        accepted = {}

        def energy_and_gradient(q):
            nonlocal evaluations
            evaluations += 1
            x = x0 + reduction.expand(q).reshape(x0.shape)
            try:
                session.set_positions(x)
            except LatticeError:   # an element inverted: the line search backs off
                return np.inf, np.zeros_like(q)
            r = reduction.force(session.last_forces())
            energy = float(session.lmp.get_thermo("pe"))
            if energy <= accepted.get("energy", np.inf):
                accepted.update(q=q.copy(), energy=energy, fmax=float(np.abs(r).max()))
            return energy, -r

        res = minimize(energy_and_gradient, np.zeros(len(free)), jac=True, method="L-BFGS-B",
                       options=dict(gtol=force_tolerance, ftol=0.0, maxiter=max_iterations,
                                    maxfun=10 * max_iterations, maxcor=20))
        iterations += int(res.nit)
        session.set_positions(x0 + reduction.expand(accepted["q"]).reshape(x0.shape))
        evaluations += 1
        fmax = accepted["fmax"]
        if fmax <= force_tolerance or fmax >= best:
            break
        best = fmax
    return NewtonStats(fmax <= force_tolerance, iterations, evaluations, 0, fmax, 0)


def tied_fallback(session, lattice, free, box_length, force_tolerance, newton):
    """Where Newton found no minimum of a tied (graded) lattice: L-BFGS (`lbfgs_minimize`) from
    Newton's last state, then Newton (``newton()`` -> NewtonStats: the caller's own options and
    counts) from L-BFGS's, alternating at most `TIED_ROUNDS` times while the largest force falls.
    Returns (the last minimiser's NewtonStats, converged or not, L-BFGS's force evaluations and
    iterations).

    Past a snap to another branch Newton starts near a saddle, where its shifted steps are short;
    L-BFGS leaves it but, like LAMMPS's CG on a stiff film, may stall above the tolerance in
    round-off of the energy; from there, near the new minimum, Newton converges."""
    best = np.inf
    evaluations = iterations = 0
    for _ in range(TIED_ROUNDS):
        stats = lbfgs_minimize(session, lattice, free, box_length, force_tolerance)
        evaluations += stats.force_evaluations
        iterations += stats.iterations
        if stats.converged:
            break
        stats = newton()
        iterations += stats.iterations
        if stats.converged or stats.max_force >= best:
            break
        best = stats.max_force
    return stats, evaluations, iterations
