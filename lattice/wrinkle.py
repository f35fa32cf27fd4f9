"""Compression of a periodic film-substrate bilayer in LAMMPS: onset and growth of wrinkles.

Protocol (instead of the published hot-MD + FIRE + long MD at every 0.001 of strain):
  * the periodic box is shrunk in x, then the energy is minimised to a tolerance on the largest
    force component: by LAMMPS's CG from an affine remap, or (min_style "newton") by Newton with
    the lattice's own Hessian on LAMMPS's energy and forces (newton_min.py) from a PathPredictor
    guess, with CG (then FIRE) where Newton finds no minimum; bottom row held in y; no pair
    style, no indenter;
  * the instability is seeded deliberately: the lattice's own critical mode (lowest eigenvector
    of its Hessian at onset) with a small amplitude, plus a much smaller period-2L/n component so
    that period doubling is not suppressed by symmetry;
  * onset is found sharply where the lowest eigenvalue of the Hessian of the flat, homogeneously
    compressed cell crosses zero (root of a smooth function of strain);
  * the model has no self-contact: every equilibrium's top row is checked, and a surface that
    crosses itself (a fold closed past contact) stops the path with SurfaceSelfContact.

A graded bilayer (`builders.graded_bilayer`: spacing 1 in the film and the substrate's top rows,
coarser below, hanging nodes tied) is relaxed by Newton, alternating with L-BFGS in the same
reduced unknowns where Newton finds no minimum (LAMMPS's minimisers cannot keep the ties), and
its stability is that of the reduced Hessian T^T K T (`ties.Reduction`).

Only configurations and counts come out of here; amplitudes, spectra and the onset fit are defined
once in the comparison layer.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla
from scipy.optimize import minimize_scalar

from . import mpi_world
from .builders import Grading, Material, bilayer, graded_bilayer
from .engine import DEFAULT_FORCE_TOLERANCE, Closing, LatticeError, LatticeSession, MinimizationFailed
from .hessian import energy_and_forces, stiffness_matrix
from .linalg import symmetric_lu
from .newton_min import newton_minimize, start_vector, tied_fallback
from .ties import Reduction, hanging_dofs


class SurfaceSelfContact(RuntimeError):
    """The top row of an equilibrium crosses itself (a fold closed through contact, which the
    model does not have). ``last_good_strain``: the last strain whose equilibrium passed the check;
    ``strain``: the one that did not; ``atoms``: 0-based ids of the two crossing top-row segments'
    first atoms; ``where``: their current positions."""

    def __init__(self, last_good_strain, strain, atoms, where):
        (xa, ya), (xb, yb) = where
        super().__init__(
            f"the top surface touches itself between strain {last_good_strain:.4f} (last good) and "
            f"{strain:.4f}: the top-row segment from atom id {atoms[0] + 1} at ({xa:.2f}, {ya:.2f}) "
            f"crosses the one from atom id {atoms[1] + 1} at ({xb:.2f}, {yb:.2f}); the lattice "
            "has no self-contact, so the path stops")
        self.last_good_strain, self.strain = last_good_strain, strain
        self.atoms, self.where = atoms, where


class CompressionStopped(LatticeError):
    """No equilibrium found at ``strain`` (Newton, CG and FIRE all failed; the session no longer
    holds a valid state). ``last_good_strain`` and ``last_good_neck`` (surface_neck of the last
    equilibrium: a fold closing shows as a narrow neck) say where the path stopped."""

    def __init__(self, last_good_strain, strain, last_good_neck, cause):
        super().__init__(
            f"no equilibrium found at strain {strain:.4f} (last good {last_good_strain:.4f}, where "
            f"the narrowest neck of the top surface is {last_good_neck:.3g} wide, distance between "
            f"top-row atoms more than {NECK_SEPARATION} apart along the row): {cause}")
        self.last_good_strain, self.strain, self.last_good_neck = last_good_strain, strain, last_good_neck


#: atoms along the top row beyond which two surface atoms count as different parts of the surface
#: (a quarter of the paper's wavelength): their distance is the neck of a closing fold
NECK_SEPARATION = 10


def surface_neck(x, y, period, separation=NECK_SEPARATION):
    """Smallest distance between two points of the periodic row (x, y) (surface order, periodic
    images included) more than `separation` points apart along the row."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    k = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :])
    far = np.minimum(k, n - k) > separation
    return min(float(np.hypot(x[:, None] - x[None, :] - shift, y[:, None] - y[None, :])[far].min())
               for shift in (0.0, period, -period))


def _orientation(p, q, r):
    """Sign-carrying area of the triangle p q r (arrays of points, last axis x, y)."""
    return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])


def surface_crossing(x, y, period):
    """First pair (i, j) of segments of the periodic polyline through (x, y) (points in surface
    order, segment k from point k to k + 1, the last one closing onto point 0 shifted by `period`)
    that properly cross, j possibly a periodic image (then j is its index in the cell); None if
    there is none. Segments sharing an end point have a zero orientation there: not a crossing."""
    p = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    q = np.roll(p, -1, axis=0)
    q[-1, 0] += period
    n = len(p)
    i, j = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    for shift in (0.0, period, -period):
        # the closing segment and the image of the first share the point x[0] + period, which the
        # shift reproduces only to round-off: their orientations there are noise that can read as
        # a crossing (a flat cell was stopped as "self-contact" at strain 0.025 that way)
        seam = (i == n - 1) & (j == 0) if shift > 0 else (i == 0) & (j == n - 1)
        pick = i < j if shift == 0.0 else ~seam
        a, b, c, d = p[i[pick]], q[i[pick]], p[j[pick]] + [shift, 0.0], q[j[pick]] + [shift, 0.0]
        cross = ((_orientation(a, b, c) * _orientation(a, b, d) < 0)
                 & (_orientation(c, d, a) * _orientation(c, d, b) < 0))
        if cross.any():
            k = int(np.argmax(cross))
            return int(i[pick][k]), int(j[pick][k])
    return None


def check_minimiser(min_style, grading: Grading | None):
    """ValueError unless a graded bilayer (`grading` not None) is relaxed by Newton
    (min_style "newton"): LAMMPS's minimisers move every atom along its own force and cannot
    keep the hanging nodes tied (`ties`)."""
    if grading is not None and min_style != "newton":
        raise ValueError(f"a graded bilayer is relaxed by Newton only (min_style 'newton'): "
                         f"LAMMPS's {min_style} cannot keep its hanging nodes tied")


class BilayerCompression(Closing):
    """A periodic bilayer L elements wide, H rows deep of which h are film, in one LAMMPS session.

    ``grading``: a `builders.Grading` for a graded lattice (min_style "newton" only, with
    `newton_min.tied_fallback` behind it), None for the uniform one."""

    def __init__(self, Gs, lam_s, Gf, lam_f, h, L, H, force_tolerance=DEFAULT_FORCE_TOLERANCE,
                 min_style="cg", grading: Grading | None = None):
        for name, v in (("h", h), ("L", L), ("H", H)):
            if v != int(v) or v < 1:
                raise ValueError(f"{name} must be a whole number of lattice spacings >= 1, got {v}")
        if h >= H:
            raise ValueError(f"film thickness h = {h} must be smaller than the body height H = {H}")
        self.L, self.H, self.h = int(L), int(H), int(h)
        self.substrate, self.film = Material(Gs, lam_s), Material(Gf, lam_f)
        check_minimiser(min_style, grading)
        if grading is None:
            self.lattice = bilayer(self.L, self.H - self.h, self.h, self.substrate, self.film,
                                   periodic_x=True)
        else:
            self.lattice = graded_bilayer(self.L, self.H, self.h, self.substrate, self.film,
                                          grading, periodic_x=True)
        self.grading = grading
        self.onset_force_evaluations = 0  # Newton iterations on the flat column (numpy)
        # "newton": Newton with the lattice's Hessian on LAMMPS's energy and forces (newton_min),
        # LAMMPS's CG where it does not reach a minimum
        self.newton = min_style == "newton"
        self.force_tolerance = force_tolerance
        self.newton_stats = {"calls": 0, "fallbacks": 0, "factorizations": 0, "negative_curvature_steps": 0}
        self.fire_fallbacks = 0  # CG minimisations that failed and were done by FIRE
        self.session = LatticeSession(self.lattice, force_tolerance=force_tolerance,
                                      max_step=0.01, min_style="cg" if self.newton else min_style)
        self.session.hold("bottom", x=False, y=True)
        self.strain = 0.0
        self.force_evaluations = 0
        self.substep_rescues = 0  # increments halved after every minimiser failed
        self._equilibrium = (0.0, self.lattice.positions)  # (strain, positions) of the last one
        top = self.lattice.groups["top"]
        self.top = top[np.argsort(self.lattice.positions[top, 0])]

    @property
    def atoms(self):
        return self.lattice.n_atoms

    def box_length(self, strain=None):
        return self.L * (1.0 - (self.strain if strain is None else strain))

    def compress_to(self, strain, start=None, substeps=2):
        """Shrink the periodic box to L (1 - strain), minimise from `start` (n, 2 positions) and
        check the equilibrium's surface: SurfaceSelfContact if the top row crosses itself.

        Default start: x scaled with the box, y scaled by the inverse ratio about the bottom (both
        layers are nearly incompressible). Without the y part the stiff film starts with a
        volumetric error of lam_f * ln J and CG, slowed by the film/substrate stiffness contrast,
        may not recover within its iteration budget.

        If every minimiser fails, the increment from the last equilibrium is halved, at most
        `substeps` times over (a snap or a closing fold that defeats them over one increment may
        be followed in shorter ones); then CompressionStopped.
        """
        if not 0 <= strain < 1:
            raise ValueError(f"compressive strain must be in [0, 1), got {strain}")
        if start is None:
            ratio = (1.0 - strain) / (1.0 - self.strain)
            start = self.positions() * [ratio, 1.0 / ratio]
        good_strain, good_x = self._equilibrium
        try:
            stats = self._minimize_from(strain, start)
        except (LatticeError, MinimizationFailed) as exc:
            if substeps == 0 or strain == good_strain:
                neck = surface_neck(*self._unwrapped_surface(good_x, good_strain))
                raise CompressionStopped(good_strain, strain, neck, exc) from exc
            self.substep_rescues += 1
            self.change_box(good_strain)
            self.session.set_positions(good_x)
            self.force_evaluations += 1
            self.compress_to(0.5 * (good_strain + strain), substeps=substeps - 1)
            return self.compress_to(strain, substeps=substeps - 1)
        self.check_surface(good_strain)
        self._equilibrium = (strain, self.positions())
        return stats

    def _minimize_from(self, strain, start):
        self.change_box(strain)
        self.session.set_positions(start)
        self.force_evaluations += 1  # set_positions' evaluation
        if self.newton:
            stats = self._newton()
            if stats.converged:
                return stats
            self.newton_stats["fallbacks"] += 1  # CG (L-BFGS if tied) goes on from Newton's last state
            if self.grading is not None:
                return self._tied_fallback()
        try:  # CG's budget: a few times what it needs on a smooth increment of this path
            stats = self.session.minimize(max_iterations=20000 if self.newton else 100000)
        except MinimizationFailed as exc:
            if self.session.min_style != "cg":
                raise
            # a snap to another branch (period doubling) can defeat CG's line search with the
            # small dmax a stiff film needs; FIRE (the published scripts' minimiser) follows it
            self.force_evaluations += exc.stats.force_evaluations
            self.fire_fallbacks += 1
            self.session.commands("min_style fire")
            try:
                stats = self.session.minimize()
            finally:
                self.session.commands("min_style cg")
        self.force_evaluations += stats.force_evaluations
        return stats

    def _newton(self):
        """`newton_minimize` from the session's positions, its counts added to the cell's."""
        stats = newton_minimize(self.session, self.lattice, self._free_dofs(), self.box_length(),
                                self.force_tolerance)
        s = self.newton_stats
        s["calls"] += 1
        self.force_evaluations += stats.force_evaluations
        s["factorizations"] += stats.factorizations
        s["negative_curvature_steps"] += stats.negative_curvature_steps
        return stats

    def _tied_fallback(self):
        """Where Newton found no minimum of a graded (tied) bilayer:
        `newton_min.tied_fallback`; MinimizationFailed if it reaches no minimum either."""
        stats, evaluations, _ = tied_fallback(self.session, self.lattice, self._free_dofs(),
                                              self.box_length(), self.force_tolerance, self._newton)
        self.force_evaluations += evaluations
        if not stats.converged:
            raise MinimizationFailed("neither Newton nor L-BFGS found a minimum of the graded "
                                     "bilayer (LAMMPS's minimisers cannot keep its ties)", stats)
        return stats

    def change_box(self, strain):
        """Periodic length to L (1 - strain); atoms are not moved (see compress_to)."""
        if not 0 <= strain < 1:
            raise ValueError(f"compressive strain must be in [0, 1), got {strain}")
        self.session.commands(f"change_box all x final 0.0 {self.box_length(strain):.15g} units box")
        self.strain = strain

    def energy_at(self, x):
        """Energy of positions x (n, 2) in the current box (one force evaluation, counted);
        +inf where an element inverts."""
        try:
            self.session.set_positions(x)
        except LatticeError:
            return np.inf
        finally:
            self.force_evaluations += 1
        return float(self.session.lmp.get_thermo("pe"))

    def amplitude_along(self, base, direction, smallest):
        """The amplitude a >= `smallest` minimising the energy of base + a direction in the current
        box: bracketed by doubling from `smallest`, then Brent's bounded search (about 15 energy
        evaluations). Past onset, with the flat state as base and the critical mode as direction,
        this starts the minimiser near the wrinkled branch instead of at the saddle, where CG
        needs tens of thousands of evaluations to grow a small seed along a nearly flat valley."""
        energy = lambda a: self.energy_at(base + a * direction)
        a, e_a = smallest, energy(smallest)
        while True:
            e_next = energy(2 * a)
            if e_next >= e_a:
                break
            a, e_a = 2 * a, e_next
        if a == smallest:
            return smallest
        res = minimize_scalar(energy, bounds=(0.5 * a, 2 * a), method="bounded",
                              options={"xatol": 1e-3 * a})
        return float(res.x) if res.fun < e_a else a

    def wrinkled_start(self, strain, direction, smallest):
        """Start of the first minimisation past the onset, in the box of `strain`: the flat state
        (`flat_state`) plus `direction` (an imperfection, largest y displacement 1) at the
        amplitude >= `smallest` that minimises the energy along it (`amplitude_along`). The
        flat state is a saddle there; from a small seed on it Newton's shifted steps and CG grow
        the wrinkle slowly along a nearly flat valley."""
        self.change_box(strain)
        flat = self.flat_state(strain)
        return flat + self.amplitude_along(flat, direction, smallest) * direction

    def reset(self):
        """Back to the reference box and positions."""
        self.session.commands(f"change_box all x final 0.0 {self.L} units box")
        self.strain = 0.0
        self.session.set_positions(self.lattice.positions)
        self._equilibrium = (0.0, self.lattice.positions)

    def positions(self):
        return self.session.positions()

    def displace(self, u):
        """Add a displacement field u (n, 2) to the current positions."""
        self.session.set_positions(self.positions() + u)

    def surface(self):
        """Top row (reference x, current x, current y), ordered along x."""
        x = self.positions()
        return self.lattice.positions[self.top, 0], x[self.top, 0], x[self.top, 1]

    def _unwrapped_surface(self, positions=None, strain=None):
        """Top row (current x, y, box length) of `positions` at `strain` (default: the session's)
        with x continuous along the row: LAMMPS wraps positions into the box, and neighbours
        are about one spacing apart."""
        if positions is None:
            _, x, y = self.surface()
        else:
            x, y = positions[self.top, 0], positions[self.top, 1]
        box = self.box_length(strain)
        dx = np.diff(x)
        return x[0] + np.concatenate([[0.0], np.cumsum(dx - box * np.round(dx / box))]), y, box

    def check_surface(self, last_good_strain):
        """SurfaceSelfContact if the top row of the current state crosses itself or a periodic
        image of itself (`last_good_strain`: the last strain that passed, for the message)."""
        x, y, box = self._unwrapped_surface()
        pair = surface_crossing(x, y, box)
        if pair is not None:
            atoms = tuple(int(self.top[k]) for k in pair)
            raise SurfaceSelfContact(last_good_strain, self.strain, atoms,
                                     tuple((float(x[k]), float(y[k])) for k in pair))

    # -- stability of the flat state -------------------------------------------------------
    def flat_state(self, strain):
        """Positions of the flat cell homogeneously compressed to `strain`, in equilibrium.

        The flat state is invariant under x-translation by one spacing: it is solved on a periodic
        column 10 elements wide (the same rows) and replicated. It is homogeneous in each layer,
        which a graded lattice holds exactly, so the uniform column also gives a graded cell's
        nodes their heights (every node sits at a whole reference height). On that column
        Newton's method on the lattice energy (hessian.py, checked against LAMMPS by the tests) converges in a few
        iterations, where LAMMPS's CG, slowed by the film/substrate stiffness contrast, stalls
        (seen at strain 1e-4: max force 0.018 after 1e5 iterations).
        """
        column = bilayer(10, self.H - self.h, self.h, self.substrate, self.film, periodic_x=True)
        ref = column.positions
        x = ref * [1.0 - strain, 1.0 / (1.0 - strain)]
        fixed = np.zeros(2 * column.n_atoms, dtype=bool)
        fixed[2 * column.groups["bottom"] + 1] = True
        fixed[0] = True
        free = np.flatnonzero(~fixed)
        length = 10 * (1.0 - strain)
        # round-off of the energy: a sum over elements of terms of size (G + lam) A0, so its
        # floor grows with the stiffest modulus and the column's size (the energy itself is a
        # small difference of such terms near the reference state). Round-off of a force: terms
        # modulus x (difference of two positions), the positions up to the column's height, so
        # about eps x modulus x height; measured (plain Newton on this column, iterations 3-10,
        # strain 0.01, lam_f = 4e3, 4e4, 4e5, H = 10 to 3000): the largest residual is 0.5 to
        # 0.93 of that (lam_f = 4e4, H = 3000: 7e-9 to 2e-8, above a fixed 1e-8). The test asks
        # for 1e-8 or four times that round-off, whichever is larger (a floor in proportion to
        # the modulus alone falls below the round-off of columns deeper than about 5000).
        modulus = max(m.G + m.lam for m in column.materials)
        energy_noise = 1e-14 * modulus * column.n_atoms
        height = float(np.abs(ref).max())
        force_floor = max(1e-8, 4.0 * np.finfo(float).eps * modulus * height)
        for iteration in range(50):
            energy, f = energy_and_forces(column, x, length)
            residual = f.ravel()[free]
            if np.abs(residual).max() < force_floor:
                break
            K = stiffness_matrix(column, x, length)[free][:, free]
            step = np.zeros(x.size)
            step[free] = spla.spsolve(K.tocsc(), residual)
            alpha = 1.0
            while True:  # backtrack on energy; trial states with inverted elements are refused
                trial = x + alpha * step.reshape(x.shape)
                try:
                    if energy_and_forces(column, trial, length)[0] <= energy + energy_noise:
                        break
                except ValueError:
                    pass
                alpha *= 0.5
                if alpha < 1e-8:
                    raise RuntimeError(f"Newton on the flat column at strain {strain} found no descent")
            x = trial
            self.onset_force_evaluations += 1
        else:
            raise RuntimeError(f"Newton on the flat column at strain {strain} did not converge: "
                               f"max residual {np.abs(residual).max():.3e}")
        rows = x[::10, 1]  # first atom of every row
        ref = self.lattice.positions
        return np.column_stack([ref[:, 0] * (1.0 - strain), rows[np.round(ref[:, 1]).astype(int)]])

    def _free_dofs(self):
        n = self.atoms
        fixed = np.zeros(2 * n, dtype=bool)
        fixed[2 * self.lattice.groups["bottom"] + 1] = True  # held in y
        fixed[0] = True  # x translation of the periodic cell
        return np.setdiff1d(np.flatnonzero(~fixed), hanging_dofs(self.lattice))

    def lowest_modes(self, x, strain, k=2):
        """Lowest k eigenpairs of the lattice Hessian at positions x in the cell compressed to
        `strain`. (Holding one atom in x leaves a soft, never-negative near-translation mode.)"""
        reduction = Reduction(self.lattice, self._free_dofs())
        K = reduction.matrix(stiffness_matrix(self.lattice, x, self.box_length(strain)))
        # shift-invert about zero: the eigenvalues nearest zero, negative ones included (K is
        # singular only exactly at a crossing). SuperLU with the minimum-degree ordering on
        # A^T + A: COLAMD, the default inside eigsh, fills these lattices twice as much.
        lu = spla.splu(K, permc_spec="MMD_AT_PLUS_A")
        inverse = spla.LinearOperator(K.shape, matvec=lu.solve, dtype=float)
        vals, vecs = spla.eigsh(K, k=k, sigma=0.0, which="LM", OPinv=inverse, v0=start_vector(K.shape[0]))
        order = np.argsort(vals)
        modes = np.array([reduction.expand(vecs[:, j]) for j in order])
        return vals[order], modes.reshape(k, self.atoms, 2)

    def negative_eigenvalue_count(self, strain):
        """Number of negative eigenvalues of the flat state's Hessian (Sylvester's inertia).

        `linalg.symmetric_lu`: shift-invert eigenvalues alone cannot tell, they are the ones
        nearest zero, not the lowest.
        """
        reduction = Reduction(self.lattice, self._free_dofs())
        K = stiffness_matrix(self.lattice, self.flat_state(strain), self.box_length(strain))
        count = symmetric_lu(reduction.matrix(K))[1]
        if count is None:
            raise RuntimeError("the symmetric factorisation pivoted off the diagonal: no inertia")
        return count

    def critical_strain(self, strain_bracket=(1e-4, 0.3), xtol=1e-6):
        """Strain where the flat state first loses positive definiteness (bisection on the
        inertia), and the critical mode: the eigenvector whose eigenvalue vanishes there.

        A geometric grid finds the first unstable strain, bisection narrows it to xtol. On several
        MPI ranks both are rank 0's: they set the path's strains and its seed, and each rank's
        own inertia counts and eigenvectors may differ in round-off.
        """
        lo, hi = strain_bracket
        if self.negative_eigenvalue_count(lo):
            raise RuntimeError(f"the flat state is already unstable at strain {lo}")
        for e in np.geomspace(lo, hi, 16)[1:]:
            if self.negative_eigenvalue_count(e):
                hi = e
                break
            lo = e
        else:
            raise RuntimeError(f"no loss of stability of the flat state below strain {hi}")
        while hi - lo > xtol:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if self.negative_eigenvalue_count(mid) else (mid, hi)
        root = 0.5 * (lo + hi)
        vals, modes = self.lowest_modes(self.flat_state(root), root)
        return mpi_world.bcast_object((root, modes[int(np.argmin(np.abs(vals)))]))

    def close(self):
        self.session.close()


def mirror_symmetric(lattice_positions, mode, L, spacing=1):
    """`mode` made mirror symmetric about the vertical line through its largest top-surface |u_y|:
    (u + mirror image) / 2, with u_x odd and u_y even about that line; returns (mode, x of the line).
    On a graded lattice whose coarsest spacing is `spacing` the line is the nearest multiple of
    spacing / 2, about which the lattice is its own mirror image.

    A critical mode of the periodic cell comes as a sin/cos pair; an arbitrary combination puts
    the wrinkles at an arbitrary phase along the lattice, where the phase is neutral but for the
    lattice's discreteness (Hessian eigenvalue ~1e-12) and Newton's step along it is unbounded.
    A symmetric seed keeps the whole path symmetric: no force along the phase.
    """
    X, Y = np.round(lattice_positions).astype(np.int64).T
    top = Y == Y.max()
    crest = int(X[top][np.argmax(np.abs(mode[top, 1]))])
    two_c = int(spacing * np.round(2 * crest / spacing)) if spacing > 1 else 2 * crest
    index = {(x, y): i for i, (x, y) in enumerate(zip(X % L, Y))}
    image = np.array([index[((two_c - x) % L, y)] for x, y in zip(X, Y)])
    sym = 0.5 * (mode + mode[image] * [-1.0, 1.0])
    return sym, 0.5 * two_c


def seed_imperfection(lattice_positions, mode, amplitude, L, n_waves, subharmonic_fraction,
                      symmetric=False, spacing=1):
    """Imperfection: `mode` (made mirror symmetric if `symmetric`, see mirror_symmetric, whose
    `spacing` it passes on) scaled so its largest y displacement is `amplitude`, plus a vertical
    cos(pi n (x - x_c) / L) field (period 2L/n; x_c the symmetry line, else 0) of relative size
    `subharmonic_fraction`, decaying with depth."""
    mode, x_c = (mirror_symmetric(lattice_positions, mode, L, spacing) if symmetric
                 else (mode, 0.0))
    u = mode / np.abs(mode[:, 1]).max() * amplitude
    if n_waves >= 2 and subharmonic_fraction > 0:
        x, y = lattice_positions[:, 0], lattice_positions[:, 1]
        depth = y.max() - y
        k = np.pi * n_waves / L
        u[:, 1] += subharmonic_fraction * amplitude * np.cos(k * (x - x_c)) * np.exp(-k * depth)
    return u


class PathPredictor:
    """Start guesses along the compression path of a `BilayerCompression`, from its equilibria.

    An equilibrium x(e) is split into the flat state (`BilayerCompression.flat_state`: exact, and
    cheap: Newton on a narrow column) and the wrinkle v = x - flat(e). Past the onset e_c the
    wrinkle of a supercritical pitchfork grows as sqrt(e - e_c), so v is extrapolated linearly in
    s = sqrt(e - e_c) from the last two equilibria (exact to leading order right after onset, where
    a secant in e overshoots; far from onset both are smooth). Below onset the guess is the flat
    state itself. The equilibria are what the minimiser finds from the guess: only the number of
    force evaluations depends on it.
    """

    def __init__(self, cell: BilayerCompression, critical_strain):
        self.cell, self.critical_strain = cell, float(critical_strain)
        self.history = []  # (s, v) of the last two equilibria

    def _s(self, strain):
        """sqrt(e - e_c); 0 within 1e-3 e_c of the onset, where the equilibrium keeps whatever
        amplitude it was seeded with (the mode is neutral) and is no base for extrapolation."""
        excess = strain - self.critical_strain
        return np.sqrt(excess) if excess > 1e-3 * self.critical_strain else 0.0

    @property
    def wrinkled(self):
        """True once an equilibrium past the onset has been recorded."""
        return bool(self.history) and self.history[-1][0] > 0

    def record(self, strain, x):
        v = x - self.cell.flat_state(strain)
        length = self.cell.box_length(strain)
        v[:, 0] -= length * np.round(v[:, 0] / length)  # minimum image: atoms wrapped by LAMMPS
        self.history = (self.history + [(self._s(strain), v)])[-2:]

    def predict(self, strain):
        """Guess of the positions at `strain`: the flat state plus the extrapolated wrinkle (none
        before an equilibrium past the onset is known)."""
        flat = self.cell.flat_state(strain)
        if not self.wrinkled:
            return flat
        (s1, v1) = self.history[-1]
        s0, v0 = self.history[-2] if len(self.history) == 2 else (0.0, 0.0 * v1)
        if s1 == s0:
            return flat + v1
        return flat + v1 + (v1 - v0) * (self._s(strain) - s1) / (s1 - s0)
