r"""Adhesion of a wrinkled bilayer to a large rigid cylinder (paper Sec. 5): compress, indent and
retract in one continuous FEM state.

Stage 1, compression (:func:`wrinkled_state`). The periodic bilayer cell of
:func:`fem.wrinkle.compress_bilayer` (substrate ``Gs, lam_s`` under a film ``Gf, lam_f`` of
thickness ``h``, cell ``L x H``, bottom held in y, ``n_waves`` wrinkles seeded by a geometric
imperfection) is compressed to ``strain`` along that module's post-buckling path (output
strains every :data:`PATH_STRAIN_STEP`, then ``strain``). The indenter is not there at all during this
stage (the same as parked out of reach: the adhesion term is zero beyond the law's range).
``strain = 0`` is the flat reference bilayer on the same mesh (only the imperfection, of
amplitude ``seed_amplitude``, is there). Folds or self-contact of the surface stop the path with
:class:`fem.wrinkle.SurfaceSelfContact` / :class:`fem.wrinkle.PathStopped` (raised unchanged).

The compressed state is cached on disk (``cache_dir``, a folder the caller chooses): an ``.npz``
holding the imperfect mesh vertices and the state vectors (u, p), keyed by a hash of every
bilayer, mesh, seed and strain parameter and written atomically (:mod:`fem.files`), so a sweep
over the adhesion law does not recompute it and an interrupted sweep resumes. Every output
strain of the path is cached the same way as it is passed, and a path starts from the cached
state at the highest strain on its way: strain 0.2 goes on from a cached 0.15, and an
interrupted compression loses at most one segment of PATH_STRAIN_STEP. A cache file that cannot
be read or is not the cell its name says (other parameters, mesh or sizes) is named on stderr
and recomputed (replaced when the path passes its strain): a damaged file never stops a run.

Stage 2-3, indentation and retraction (:func:`wrinkled_indentation`). The cell stays compressed:
the periodic ties are held at ``strain`` (:class:`HeldConstraints`) while the load parameter of
the Newton solver becomes the indenter depth ``d``. The indenter (radius ``R``, adhesion
``law`` and ``gap_function`` passed by the caller, as in :mod:`fem.indent`) is centred over the
wrinkle crest nearest the middle of the compressed cell (the highest surface point within half
a wavelength of it, its x refined by a parabola through the neighbouring nodes), its lowest
point starting ``initial_gap`` above the highest surface point of the cell
(:func:`wrinkled_indentation` returns that :class:`fem.indent.IndentationProblem`; its path in
depth is followed by the caller, as the homogeneous JKR block's).

Symmetry. The full periodic cell is solved: the seed carries a period-doubling component with
an arbitrary phase and the crest's neighbours are not mirror images of each other, so the
wrinkle pattern is not exactly symmetric about any crest, and a half model would impose a
symmetry the body does not have. The indenter's periodic images (at +-L (1 - strain)) are far
out of range for R << L; for R comparable to L the caller must check that the contact stays
well inside the cell.

Mesh: :func:`fem.wrinkle.bilayer_cell_mesh` (``wrinkle_mesh`` options): elements of about one
film row at the top all along the periodic surface (the whole wrinkled surface is a potential
contact zone; by default ``max_aspect`` 1.4 film rows long, at least 32 per wavelength),
``film_layers`` rows through the film, rows growing by ``growth`` with depth up to ``bulk_size``
and x intervals merged deep down.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .adhesion_term import CylinderAdhesion
from .constraints import Constraints
from .files import READ_ERRORS, Unreadable, read_npz, say_unreadable, write_npz
from .indent import IndentationProblem, default_newton_options
from .newton import NewtonOptions, NewtonSolver, State
from .solid import Solid
from .wrinkle import DEFAULT_MESH, bilayer_solid, compress_bilayer, compression_newton_options
# the imperfect cell and its periodic ties exactly as compress_bilayer builds them (rebuilt when
# the compressed state comes from the cache)
from .wrinkle import _periodic_constraints, _perturbed_solid

__all__ = ["HeldConstraints", "WrinkledState", "wrinkled_state", "wrinkled_indentation", "newton_options",
           "CACHE_VERSION", "PATH_STRAIN_STEP"]

#: Bumped whenever the cached content or the compression protocol changes.
CACHE_VERSION = 1


class HeldConstraints:
    """``constraints`` with their load parameter held at ``t_held``: u = S z + g(t_held) whatever
    the solver's load parameter (here the indenter depth) is. Everything else is delegated."""

    def __init__(self, constraints: Constraints, t_held: float):
        self._constraints, self.t_held = constraints, float(t_held)

    def __getattr__(self, name):
        return getattr(self._constraints, name)

    def prescribed(self, t):
        return self._constraints.prescribed(self.t_held)

    def expand(self, z, t):
        return self._constraints.expand(z, self.t_held)


@dataclass
class WrinkledState:
    """The compressed cell: ``solid`` (imperfect reference body), ``constraints`` (periodic ties,
    load parameter = strain), equilibrium ``state`` at ``strain`` and ``info`` (see
    :func:`wrinkled_state`)."""

    solid: Solid
    constraints: Constraints
    state: State
    strain: float
    info: dict


#: Output strains of the compression path below the target: every 0.01 (the solver cuts its
#: steps where it must, e.g. through the onset; only the end state is used here).
PATH_STRAIN_STEP = 0.01


def _path_strains(strain):
    return np.append(np.arange(1, math.ceil(strain / PATH_STRAIN_STEP - 1e-9)) * PATH_STRAIN_STEP, strain)


def newton_options(**changes):
    """Newton settings of this module: those of :mod:`fem.indent` (``indentation=True``) or of
    :func:`fem.wrinkle.compress_bilayer` with 300 iterations a step (``indentation=False``), with
    SuperLU's minimum-degree ordering of A^T + A. The rules and their reasons:

    * no stall test: near a nearly neutral mode (period doubling of the compressed cell) a Newton
      run slides along it for a couple of hundred iterations, |R| rising and falling while E
      falls all the way, and converges; a test of flat |R| and E cut such runs and made the path
      crawl;
    * minimum-degree ordering: on the periodic cell it fills a third of what geometric nested
      dissection does (reports/fem-timing.md);
    * the depth steps converge to |R| <= 3e-5 of the force scale: with the stiff film in contact
      the residual stalls at a round-off floor that a tighter tolerance cannot pass (the step
      would be cut for nothing); the force left unbalanced is then at most about 1e-4 of the
      pull-off forces.
    """
    indentation = changes.pop("indentation", True)
    base = (dataclasses.replace(default_newton_options(), rtol=3e-5) if indentation
            else dataclasses.replace(compression_newton_options(), max_iterations=300))
    return dataclasses.replace(base, ordering="MMD_AT_PLUS_A", **changes)


def _cache_key(params):
    text = json.dumps(params, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def wrinkled_state(Gs, lam_s, Gf, lam_f, h, L, H, strain, *, n_waves, seed_amplitude=1e-3,
                   cache_dir=None, progress: Callable[[dict], None] | None = None,
                   wrinkle_mesh: dict | None = None) -> WrinkledState:
    """Stage 1: the bilayer cell compressed to ``strain`` (module docstring), from the cache in
    ``cache_dir`` when it holds this parameter set.

    ``info``: ``n_waves``, ``strain``, ``x_reference`` (top nodes' reference x in [0, L)),
    ``surface_x``, ``surface_y`` (their current positions at ``strain``: the caller measures
    amplitude and spectrum with its own definitions), ``dofs``, ``newton_iterations`` (of the
    compression path), ``rescues``, ``compression_wall_time_s`` (when it was computed; both
    summed over the runs of a path that went on from a cached strain), ``continued_from`` (the
    cached strains a path went on from, in order), ``from_cache`` (True: read from
    ``cache_file``, nothing recomputed), ``cache_file``.
    """
    strain = float(strain)
    if not (math.isfinite(strain) and 0.0 <= strain < 1.0):
        raise ValueError(f"strain must be in [0, 1) (0: the flat bilayer), got {strain!r}")
    if int(n_waves) != n_waves or n_waves < 1:
        raise ValueError(f"n_waves must be a positive integer (wrinkles in the cell), got {n_waves!r}")
    mesh = {**DEFAULT_MESH, **(wrinkle_mesh or {})}

    def cache_file(e):
        """The cache file of the path to strain e, and its key parameters."""
        params = dict(version=CACHE_VERSION, Gs=Gs, lam_s=lam_s, Gf=Gf, lam_f=lam_f, h=h, L=L, H=H,
                      strain=e, n_waves=int(n_waves), seed_amplitude=seed_amplitude, mesh=mesh,
                      path=[float(s) for s in _path_strains(e)])
        return Path(cache_dir) / f"wrinkled-{_cache_key(params)}.npz", params

    def load(e):
        """The cached state at strain e; None if there is none or it is unreadable (named)."""
        if cache_dir is None:
            return None
        file, params = cache_file(e)
        if not file.exists():
            return None
        try:
            return _load(file, params, Gs, lam_s, Gf, lam_f, h, L, H, e, seed_amplitude, mesh)
        except Unreadable as exc:
            say_unreadable(file, exc)
            return None

    def named(e):
        """An output strain as the path to it names it: the target as given, those on the way
        (k * PATH_STRAIN_STEP) rounded, so that the 15th step of 0.01 is the strain 0.15."""
        return float(e) if e >= strain else round(float(e), 12)

    def compress(before):
        """The path to ``strain``, from the cached state ``before`` on the way (or None: from 0)."""
        done = dict(newton_iterations=0, rescues=0, compression_wall_time_s=0.0, continued_from=[])
        if before is not None:
            done = {k: before.info.get(k, v) for k, v in done.items()}
            done["continued_from"] = done["continued_from"] + [before.strain]
        iterations = [done["newton_iterations"]]
        info = {}               # that of the last output strain reached

        def report(e, record):
            solid = record["solver"].solid
            if before is not None and not info and not np.allclose(solid.mesh.p, before.solid.mesh.p,
                                                                    rtol=0, atol=1e-12 * max(L, H)):
                raise _AnotherCell
            iterations[0] += record["newton_iterations"]
            e = named(e)
            info.update(
                n_waves=int(n_waves), strain=e, x_reference=np.asarray(record["x_reference"]),
                surface_x=np.asarray(record["surface_x"]), surface_y=np.asarray(record["surface_y"]),
                dofs=int(record["solver"].n_unknowns), newton_iterations=int(iterations[0]),
                rescues=done["rescues"] + int(record["rescues"]),
                compression_wall_time_s=done["compression_wall_time_s"] + float(record["wall_time_s"]),
                continued_from=done["continued_from"], from_cache=False,
                cache_file=None if cache_dir is None else str(cache_file(e)[0]))
            if cache_dir is not None:
                _save(*cache_file(e), solid, record["state"], info)
            if progress is not None:
                progress(dict(phase="compression", strain=e, newton_iterations=record["newton_iterations"]))

        path = compress_bilayer(Gs, lam_s, Gf, lam_f, h, L, H, _path_strains(strain), n_waves=int(n_waves),
                                seed_amplitude=seed_amplitude, progress=report,
                                options=newton_options(indentation=False),
                                start=None if before is None else before.state, **mesh)
        solver, state = path["solver"], path["final_state"]
        if abs(state.t - strain) > 1e-12:
            raise RuntimeError(f"compress_bilayer ended at strain {state.t}, not at {strain}")
        return WrinkledState(solver.solid, solver.constraints, state, strain, info)

    cached = load(strain)
    if cached is not None:
        return cached
    # the highest readable cached strain on the way (an unreadable one is named and passed over)
    before = next((s for s in map(load, reversed([named(e) for e in _path_strains(strain)[:-1]]))
                   if s is not None), None)
    try:
        return compress(before)
    except _AnotherCell:
        say_unreadable(before.info["cache_file"], "another imperfect cell than the one these parameters build",
                       "recomputing from strain 0")
        return compress(None)


class _AnotherCell(Exception):
    """The cached state a compression went on from holds another imperfect mesh than it builds."""


def _save(cache_file, key_params, solid, state, info):
    """One compressed state to the cache (atomically)."""
    scalars = {k: v for k, v in info.items() if not isinstance(v, np.ndarray)}
    write_npz(cache_file, vertices=solid.mesh.p, u=state.u, p=state.p,
              n_x=len(solid.mesh.boundaries["top"]), x_reference=info["x_reference"],
              surface_x=info["surface_x"], surface_y=info["surface_y"], info=json.dumps(scalars),
              parameters=json.dumps(key_params, sort_keys=True, default=float))


def _load(cache_file, key_params, Gs, lam_s, Gf, lam_f, h, L, H, strain, seed_amplitude, mesh):
    """The cached compressed cell: the flat mesh rebuilt, its vertices moved to the cached
    imperfect positions, the cached state on it. Raises :class:`fem.files.Unreadable` for a file
    that is not the cell of ``key_params`` (damaged, other parameters, another mesh or size)."""
    arrays = read_npz(cache_file, ("vertices", "u", "p", "n_x", "x_reference", "surface_x", "surface_y",
                                   "info", "parameters"))
    if str(arrays["parameters"]) != json.dumps(key_params, sort_keys=True, default=float):
        raise Unreadable("it holds another parameter set")
    try:
        info = {"continued_from": [], **json.loads(str(arrays["info"]))}  # files of before it was kept lack it
        n_x = int(arrays["n_x"])
    except READ_ERRORS + (TypeError,) as exc:
        raise Unreadable(f"info: {type(exc).__name__}: {exc}") from None
    layout = {k: v for k, v in mesh.items() if k not in ("cells_per_wavelength", "max_aspect")}
    flat = bilayer_solid(Gs, lam_s, Gf, lam_f, h, L, H, n_x, **layout)
    vertices = arrays["vertices"]
    if vertices.shape != flat.mesh.p.shape or np.abs(vertices - flat.mesh.p).max() > 10 * seed_amplitude + 1e-9:
        raise Unreadable("its vertices are not those of the mesh of these parameters")
    solid = _perturbed_solid(flat, (vertices - flat.mesh.p).T)
    if arrays["u"].shape != (solid.n_u,) or arrays["p"].shape != (solid.n_p,):
        raise Unreadable(f"a state of another size ({arrays['u'].shape}, {arrays['p'].shape} for "
                         f"{solid.n_u}, {solid.n_p} unknowns)")
    surface = [arrays[k] for k in ("x_reference", "surface_x", "surface_y")]
    if any(a.ndim != 1 or a.shape != surface[0].shape for a in surface):
        raise Unreadable("surface arrays of different shapes")
    info.update(x_reference=arrays["x_reference"], surface_x=arrays["surface_x"],
                surface_y=arrays["surface_y"], from_cache=True, cache_file=str(cache_file))
    return WrinkledState(solid, _periodic_constraints(solid), State(strain, arrays["u"], arrays["p"]),
                         strain, info)


def _crest(x, y, period, n_waves):
    """x of the crest nearest the middle of the cell (current positions of the top nodes in
    reference order): the highest node within half a wavelength, refined by a parabola."""
    middle = x[0] + 0.5 * period
    window = np.abs(x - middle) <= 0.5 * period / n_waves
    i = int(np.flatnonzero(window)[np.argmax(y[window])])
    if 0 < i < len(x) - 1:
        c2, c1, _ = np.polyfit(x[i - 1:i + 2] - x[i], y[i - 1:i + 2], 2)
        if c2 < 0:
            return float(x[i] + np.clip(-c1 / (2 * c2), x[i - 1] - x[i], x[i + 1] - x[i]))
    return float(x[i])


def wrinkled_indentation(Gs, lam_s, Gf, lam_f, h, L, H, R, law, strain, *, n_waves, initial_gap=6.0,
                         gap_function=None, seed_amplitude=1e-3, wrinkle_mesh: dict | None = None,
                         n_quadrature=8, options: NewtonOptions | None = None, cache_dir=None,
                         progress: Callable[[dict], None] | None = None):
    """The indentation problem of the bilayer compressed to ``strain`` (module docstring, stages
    1-2), ready to be followed in depth. ``n_waves``: wrinkles in the cell (the caller picks it,
    e.g. L over the onset wavelength); ``law``, ``gap_function``: as in :mod:`fem.indent`;
    ``options``: Newton settings of the depth steps (default :func:`newton_options`);
    ``cache_dir``, ``progress``: of :func:`wrinkled_state`. Returns
    ``(problem, start, wrinkle, parameters, cell)``: the :class:`fem.indent.IndentationProblem`,
    its equilibrium at depth 0, :func:`wrinkled_state`'s ``info`` with ``crest_x`` and
    ``surface_top``, the parameters that decide the path, and the :class:`WrinkledState`."""
    cell = wrinkled_state(Gs, lam_s, Gf, lam_f, h, L, H, strain, n_waves=n_waves,
                          seed_amplitude=seed_amplitude, cache_dir=cache_dir, progress=progress,
                          wrinkle_mesh=wrinkle_mesh)
    solid = cell.solid
    top = solid.boundary_nodes("top")
    top = top[np.argsort(solid.node_positions[top, 0])]
    x_top = solid.node_positions[top] + cell.state.u.reshape(-1, 2)[top]
    period = float(L) * (1.0 - cell.strain)
    x_axis = _crest(x_top[:, 0], x_top[:, 1], period, int(n_waves))
    y_top = float(x_top[:, 1].max())
    centre_y0 = y_top + float(initial_gap) + float(R)

    def center(depth):
        return np.array([x_axis, centre_y0 - depth])

    adhesion = CylinderAdhesion(solid, law, R, center, n_quadrature=n_quadrature, gap_function=gap_function)
    held = HeldConstraints(cell.constraints, cell.strain)
    solver = NewtonSolver(solid, held, terms=[adhesion], options=options or newton_options())
    problem = IndentationProblem(solid, held, adhesion, solver, x_axis, 1.0, 0.5 * period,
                                 float(initial_gap), float(R), float(Gs))
    # the cached / computed equilibrium, re-converged on this solver (the indenter is out of reach)
    start = solver.equilibrate(State(0.0, cell.state.u, cell.state.p))
    wrinkle = {**cell.info, "crest_x": x_axis, "surface_top": y_top}
    parameters = dict(Gs=Gs, lam_s=lam_s, Gf=Gf, lam_f=lam_f, h=h, L=L, H=H, R=R, strain=cell.strain,
                      n_waves=int(n_waves), initial_gap=initial_gap, seed_amplitude=seed_amplitude,
                      wrinkle_mesh={**DEFAULT_MESH, **(wrinkle_mesh or {})}, n_quadrature=n_quadrature)
    return problem, start, wrinkle, parameters, cell
