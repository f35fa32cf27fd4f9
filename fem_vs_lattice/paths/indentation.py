"""The indentation path (approach, retraction past pull-off) of either solver through the one
driver, and its record: the same keys for the FEM and the lattice.

:func:`depth_controls` holds the step settings of each solver (the curve's resolution from the
force scale of an adhesive cylinder), :func:`indentation_record` turns a followed
:class:`~fem_vs_lattice.paths.continuation.Path` into the record the scenes read: ``curve``
(per point ``depth``, ``force``, ``adhesion_energy``, ``min_gap``, ``contact_segments``,
``contact_radius``, ``phase``, ``jump``, ``descent``, ``refined``, ``iterations``,
``unstable_directions``), ``surfaces``, ``jumps`` (``phase``, ``depth_before``, ``depth``,
``force_before``, ``force_after``, ``descent``), ``pull_off_force`` (magnitude of the most
tensile retraction force), ``pull_off_depth``, ``pull_off_contact_radius``, ``pull_in_depth``,
``pull_in_force`` (the last stable state before the first approach jump), ``max_force``,
``max_contact_radius``, ``counts``, ``snapshots``, ``wall_time_s``, ``cpu_time_s``, ``complete``,
``resumed`` (per resume from a checkpoint: ``phase``, ``depth``, ``wall_time_s`` and ``cpu_time_s``
up to it).
"""
from __future__ import annotations

import math
import sys
import time

from fem_vs_lattice.paths.continuation import PathControls, PathFailed, depth_phases, follow_path
from fem_vs_lattice.paths.measures import pull_off_index

__all__ = ["depth_controls", "follow_indentation", "indentation_record", "step_counts", "IndentationFailed",
           "print_progress", "fem_indentation", "lattice_indentation", "lattice_compression", "lattice_pull_off",
           "fem_pull_off"]

#: The smallest depth step of each solver, to which every branch end is located. The lattice's
#: contact edge snaps site by site, each snap a small fold, and the pull-off force is the most
#: tensile of those teeth: it is located to 0.01. The FEM's curve is smooth between its few
#: snaps: 0.02.
DEPTH_TOLERANCE = {"fem": 0.02, "lattice": 0.01}


#: The lattice's largest departure of the force from the branch's trend in one step, and the
#: jump it marks at the smallest step: its contact edge snaps site by site, each snap a fold to
#: a nearby branch that is stable at both ends; a step across one changes the force by a
#: fraction of a unit and is told only by this departure. Each tooth of the saw is located to
#: the smallest step, and its peak is a candidate for the pull-off force.
LATTICE_FORCE_DEVIATION = 0.1


def depth_controls(solver, G=None, gamma=None, R=None, **overrides) -> PathControls:
    """Step settings of an indentation path for ``solver`` ("fem" or "lattice"): first step
    0.25, smallest :data:`DEPTH_TOLERANCE`, largest 1.0 (FEM) / 0.5 (lattice). The largest force
    change of a step (the curve's resolution) is 0.2 F0 with the force scale
    F0 = (G gamma^2 R)^(1/3) of an adhesive cylinder (7 % of the JKR pull-off force) where G,
    gamma and R are given, else 2.0; of the adhesion energy 4 gamma per contact segment (about
    two length units of adhered surface per contact edge) where gamma is given; the lattice's
    force may leave the branch's trend by :data:`LATTICE_FORCE_DEVIATION`, which also marks its
    jumps, and its steps aim at the end of each tooth of its sawtooth (``periodic_ends``).
    ``overrides``: any field of :class:`PathControls`."""
    if solver not in DEPTH_TOLERANCE:
        raise ValueError(f"solver must be one of {sorted(DEPTH_TOLERANCE)}, got {solver!r}")
    scale_known = all(v is not None and math.isfinite(v) and v > 0 for v in (G, gamma, R))
    dP = 0.2 * (G * gamma**2 * R) ** (1.0 / 3.0) if scale_known else 2.0
    gamma_known = gamma is not None and math.isfinite(gamma) and gamma > 0
    settings = dict(initial=0.25, tolerance=DEPTH_TOLERANCE[solver], max=1.0 if solver == "fem" else 0.5,
                    max_force_change=dP, max_energy_change=4.0 * gamma if gamma_known else math.inf)
    if solver == "lattice":
        settings.update(max_force_deviation=LATTICE_FORCE_DEVIATION, jump_force=LATTICE_FORCE_DEVIATION,
                        periodic_ends=True)
    settings.update(overrides)
    return PathControls(**settings)


class IndentationFailed(RuntimeError):
    """The indentation path could not be followed; ``result`` is the record of what was reached."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


def print_progress(label):
    """A progress callback printing one line per accepted point on stderr."""
    tic = time.perf_counter()

    def progress(point):
        e = point.equilibrium
        tags = " jump" * point.jump + " descent" * point.descent + " refined" * point.refined
        print(f"{label}: {point.phase} depth {point.load:.4f} force {point.force:.4f} "
              f"({e.iterations} iterations{tags}) {time.perf_counter() - tic:.0f} s",
              file=sys.stderr, flush=True)
    return progress


def follow_indentation(solver, start, controls: PathControls, *, max_depth, max_force=None,
                       retract_to=None, progress=None, snapshot=None, checkpoint=None, key=None,
                       checkpoint_every=300.0) -> dict:
    """Approach to ``max_depth`` (or the force ``max_force``), retract to ``retract_to`` or past
    pull-off, with the path solver ``solver`` from the equilibrium ``start``; returns
    :func:`indentation_record`. ``snapshot(equilibrium, label) -> str`` (optional) writes the
    headline states: start, before and after every jump, deepest, pull-off. Raises
    :class:`IndentationFailed` with the record so far."""
    phases = depth_phases(max_depth, retract_to=retract_to, max_force=max_force)
    try:
        path = follow_path(solver, start, phases, controls, progress=progress, checkpoint=checkpoint,
                           key=key, checkpoint_every=checkpoint_every)
    except PathFailed as exc:
        raise IndentationFailed(str(exc), indentation_record(exc.path)) from None
    record = indentation_record(path)
    if snapshot is not None:
        record["snapshots"] = _snapshots(path, snapshot)
    return record


def _snapshots(path, snapshot):
    pts = path.points
    wanted = [(0, "start")]
    for k, j in enumerate(path.jumps, 1):
        wanted += [(j["index"] - 1, f"{j['phase']}-before-jump-{k}"), (j["index"], f"{j['phase']}-after-jump-{k}")]
    approach = [i for i, p in enumerate(pts) if p.phase == "approach"]
    wanted.append((approach[-1], "deepest"))
    if any(p.phase == "retraction" for p in pts):
        wanted.append((pull_off_index([p.force for p in pts], [p.phase for p in pts]), "pull-off"))
    return [snapshot(pts[i].equilibrium, label) for i, label in wanted if pts[i].equilibrium.state is not None]


def indentation_record(path) -> dict:
    """The record of an indentation path (module docstring)."""
    pts = path.points
    m = [p.equilibrium.measures for p in pts]
    curve = {"depth": [float(p.load) for p in pts], "force": [float(p.force) for p in pts],
             "adhesion_energy": [x.get("adhesion_energy") for x in m], "min_gap": [x.get("min_gap") for x in m],
             "contact_segments": [x.get("contact_segments") for x in m],
             "contact_radius": [x.get("contact_radius") for x in m], "min_J": [x.get("min_J") for x in m],
             "phase": [p.phase for p in pts],
             "jump": [bool(p.jump) for p in pts], "descent": [bool(p.descent) for p in pts],
             "refined": [bool(p.refined) for p in pts],
             "iterations": [int(p.equilibrium.iterations) for p in pts],
             "unstable_directions": [p.equilibrium.unstable_directions for p in pts]}
    jumps = [dict(phase=j["phase"], depth_before=j["load_before"], depth=j["load"], force_before=j["force_before"],
                  force_after=j["force_after"], descent=j["descent"], index=j["index"]) for j in path.jumps]
    out = {"curve": curve, "surfaces": [x.get("surface") for x in m], "jumps": jumps,
           "counts": dict(path.counts), "accepted_steps": len(pts) - 1, "wall_time_s": path.wall_time_s,
           "cpu_time_s": path.cpu_time_s,
           "complete": path.complete, "message": path.message, "snapshots": [],
           "resumed": [dict(phase=r["phase"], depth=r["load"], wall_time_s=r["wall_time_s"],
                            cpu_time_s=r["cpu_time_s"]) for r in path.resumed]}
    retraction = [i for i, p in enumerate(pts) if p.phase == "retraction"]
    if retraction:
        i = pull_off_index(curve["force"], curve["phase"])
        out.update(pull_off_force=max(-pts[i].force, 0.0), pull_off_depth=pts[i].load,
                   pull_off_contact_radius=m[i].get("contact_radius"), pull_off_index=i)
    else:
        out.update(pull_off_force=None, pull_off_depth=None, pull_off_contact_radius=None, pull_off_index=None)
    first = next((j for j in jumps if j["phase"] == "approach"), None)
    out["pull_in_depth"] = first["depth_before"] if first else None
    out["pull_in_force"] = first["force_before"] if first else None
    out["max_force"] = max(p.force for p in pts)
    radii = [r for r in curve["contact_radius"] if r is not None]
    out["max_contact_radius"] = max(radii) if radii else None
    return out


def step_counts(record) -> dict:
    """What a run's size states of its path (an `indentation_record`): accepted steps, corrector
    runs, the rejected ones by reason (not converged, unstable, another signature, too large a
    force change: `continuation`), descents and the cost per kind of solver call (evaluations,
    factorisations, seconds of accepted and rejected correctors, descents, refinements)."""
    counts = record["counts"]
    return {"accepted_steps": record["accepted_steps"], "correctors": counts["correctors"],
            "rejected": {k[len("rejected_"):]: v for k, v in counts.items() if k.startswith("rejected_")},
            "descents": counts["descents"], "cost": counts.get("cost", {})}


def fem_indentation(G, lam, R, law, L=1000.0, H=800.0, *, max_depth, max_force=None, retract_to=None,
                    initial_gap=6.0, symmetric=True, mesh=None, formulation="mixed", degree=2,
                    controls: PathControls | None = None, contact_edge_gap=None, contact_half_width=None,
                    gap_function=None, progress=None, vtu_dir=None, keep_surfaces=True) -> dict:
    """The FEM indentation path of the homogeneous block (`fem.indent.indentation_problem`;
    ``law``, ``mesh``, ``formulation``, ``degree``, ``symmetric``, ``gap_function`` as there)
    through the driver: :func:`follow_indentation`'s record plus ``mesh`` (``n_unknowns``,
    ``contact_zone``), ``min_J`` and the solver's ``counts``. ``controls``: default
    :func:`depth_controls` ("fem", with the law's gamma). ``contact_edge_gap``: contact segments
    (the equilibria's signature) and, with ``contact_half_width``, the half-width per point."""
    from fem.indent import indentation_problem

    from fem_vs_lattice.paths.fem_indentation import FemIndentation

    controls = controls or depth_controls("fem", G, getattr(law, "gamma", None), R)
    controls.check()
    problem = indentation_problem(G, lam, R, law, L, H, initial_gap=initial_gap, symmetric=symmetric,
                                  mesh=mesh, formulation=formulation, degree=degree, gap_function=gap_function)
    solver = FemIndentation(problem, contact_edge_gap=contact_edge_gap, contact_half_width=contact_half_width,
                            keep_surfaces=keep_surfaces)
    if progress is not None:
        print(f"FEM indentation: {problem.solver.n_unknowns:,} unknowns", file=sys.stderr, flush=True)
    out = follow_indentation(solver, solver.start(), controls, max_depth=max_depth, max_force=max_force,
                             retract_to=retract_to, progress=progress,
                             snapshot=solver.snapshot(vtu_dir) if vtu_dir else None)
    out["mesh"] = {"n_unknowns": problem.solver.n_unknowns, "contact_zone": problem.contact_zone}
    out["min_J"] = min(out["curve"]["min_J"])
    out["solver_counts"] = solver.counts()
    return out


def lattice_indentation(G, lam, R, eps, sigma, rc, L=400, H=200, *, max_depth, max_force=None, retract_to=None,
                        initial_gap=6.0, controls: PathControls | None = None, force_tolerance=1e-6,
                        registry_shift=0.0, min_style="newton", contact_edge_gap=None, contact_half_width=None,
                        progress=None, dump_path=None, keep_surfaces=True, grading=None, checkpoint=None,
                        checkpoint_every=300.0) -> dict:
    """The lattice indentation path of the block (`lattice.indent.IndentationSession`) through
    the driver: :func:`follow_indentation`'s record plus ``atoms``, ``x_axis`` and the solver's
    ``counts``. ``controls``: default :func:`depth_controls` ("lattice", with the gamma of the
    registry-averaged law). ``contact_edge_gap``: default that of the registry-averaged law;
    ``dump_path``: a LAMMPS dump of the headline states; ``grading``: a graded block
    (`lattice.builders.Grading`, Newton only); ``checkpoint``: the path is saved there and
    resumed from it (keyed by the parameters)."""
    from lattice.indent import IndentationSession

    from fem_vs_lattice.physics.adhesion import gap_to_cylinder, lattice_adhesion_law
    from fem_vs_lattice.physics.contact import contact_edge_gap as edge_of
    from fem_vs_lattice.paths.lattice_indentation import LatticeIndentation

    law = lattice_adhesion_law(eps, sigma, rc)
    controls = controls or depth_controls("lattice", G, law.gamma, R)
    controls.check()
    edge = edge_of(law) if contact_edge_gap is None else contact_edge_gap
    with IndentationSession(G, lam, R, eps, sigma, rc, L, H, initial_gap=initial_gap, max_depth=max_depth,
                            force_tolerance=force_tolerance, registry_shift=registry_shift,
                            min_style=min_style, grading=grading) as session:
        solver = LatticeIndentation(session, session.model.surface, gap_function=gap_to_cylinder,
                                    contact_edge_gap=edge, contact_half_width=contact_half_width,
                                    x_axis=session.model.x_axis, keep_surfaces=keep_surfaces)
        key = dict(G=G, lam=lam, R=R, eps=eps, sigma=sigma, rc=rc, L=L, H=H, initial_gap=initial_gap,
                   force_tolerance=force_tolerance, registry_shift=registry_shift, min_style=min_style,
                   grading=repr(grading), atoms=session.atoms)
        out = follow_indentation(solver, solver.start(), controls, max_depth=max_depth, max_force=max_force,
                                 retract_to=retract_to, progress=progress,
                                 snapshot=solver.snapshot(dump_path) if dump_path else None,
                                 checkpoint=checkpoint, key=key, checkpoint_every=checkpoint_every)
        out.update(atoms=session.atoms, x_axis=session.model.x_axis, solver_counts=solver.counts())
    return out


def lattice_compression(Gs, lam_s, Gf, lam_f, h, L, H, strain, *, cache_dir=None, progress=None, **options):
    """(:class:`lattice.pulloff.CompressedBilayer`, from_cache): `lattice.pulloff.compressed_bilayer`
    (``options`` as there), cached in the folder ``cache_dir`` (`fem_vs_lattice.store.cached_arrays`,
    keyed by `lattice.pulloff.compression_parameters`; strain 0, nothing to compute, is not
    cached). A stored file of another shape than the bilayer's is recomputed."""
    from fem.files import Unreadable
    from lattice.pulloff import CompressedBilayer, compressed_bilayer, compression_parameters

    from fem_vs_lattice.store import cached_arrays

    bilayer = (Gs, lam_s, Gf, lam_f, h, L, H)
    params = compression_parameters(*bilayer, strain, **options)
    if strain == 0:
        return compressed_bilayer(*bilayer, 0.0, **options), False

    def compute():
        c = compressed_bilayer(*bilayer, strain, progress=progress, **options)
        return dict(positions=c.positions, box_length=c.box_length, critical_strain=c.critical_strain,
                    force_evaluations=c.force_evaluations)

    def check(a):
        shape = compressed_bilayer(*bilayer, 0.0, **options).positions.shape     # the flat bilayer: no work
        shapes = {k: v.shape for k, v in a.items()}
        if shapes != dict(positions=shape, box_length=(), critical_strain=(), force_evaluations=()):
            raise Unreadable(f"arrays of shapes {shapes}, not a compressed bilayer of {shape[0]} atoms")

    a, hit = cached_arrays(cache_dir, "bilayer", params, compute, check)
    return CompressedBilayer(a["positions"], float(a["box_length"]), float(strain), float(a["critical_strain"]),
                             int(a["force_evaluations"])), hit


def lattice_pull_off(Gs, lam_s, Gf, lam_f, h, L, H, R, eps, sigma, rc, strain, *, max_depth, initial_gap=6.0,
                     retract_to=None,
                     controls: PathControls | None = None, force_tolerance=1e-6, min_style="newton",
                     cache_dir=None, progress=None, dump_path=None, keep_surfaces=True, checkpoint=None,
                     checkpoint_every=300.0, grading=None, arc_reach=None) -> dict:
    """The lattice pull-off path of the periodic bilayer compressed to ``strain``
    (:func:`lattice_compression`, cached in ``cache_dir``; `lattice.pulloff.PulloffSession`)
    through the driver: :func:`follow_indentation`'s record plus ``atoms``, ``x_axis``,
    ``box_length``, ``centers`` (indenter centre per point), ``critical_strain``,
    ``compression_from_cache``, ``compression_force_evaluations`` and the solver's counts.
    ``checkpoint``: the path is saved there and resumed from it (keyed by the parameters).
    ``grading``: a graded bilayer's `lattice.builders.Grading` (None: the uniform one).
    ``arc_reach``: the indenter arc's kept height (None: `lattice.pulloff.PUBLISHED_ARC_REACH`)."""
    from lattice.pulloff import PUBLISHED_ARC_REACH, PulloffSession

    from fem_vs_lattice.physics.adhesion import gap_to_cylinder, lattice_adhesion_law
    from fem_vs_lattice.physics.contact import contact_edge_gap
    from fem_vs_lattice.paths.lattice_indentation import LatticeIndentation

    law = lattice_adhesion_law(eps, sigma, rc)
    controls = controls or depth_controls("lattice", Gs, law.gamma, R)
    controls.check()
    bilayer = (Gs, lam_s, Gf, lam_f, h, L, H)
    compressed, from_cache = lattice_compression(
        *bilayer, strain, force_tolerance=1e-6, cache_dir=cache_dir,
        progress=lambda m: progress and print(f"compression: {m}", file=sys.stderr), grading=grading)
    arc_reach = PUBLISHED_ARC_REACH if arc_reach is None else arc_reach
    with PulloffSession(compressed, *bilayer, R, eps, sigma, rc, initial_gap=initial_gap, max_depth=max_depth,
                        force_tolerance=force_tolerance, min_style=min_style, grading=grading,
                        arc_reach=arc_reach) as s:
        solver = LatticeIndentation(s, s.surface, gap_function=gap_to_cylinder, contact_edge_gap=contact_edge_gap(law),
                                    x_axis=s.x_axis, keep_surfaces=keep_surfaces)
        key = dict(bilayer=bilayer, R=R, eps=eps, sigma=sigma, rc=rc, strain=strain, initial_gap=initial_gap,
                   force_tolerance=force_tolerance, min_style=min_style, grading=repr(grading), atoms=s.atoms,
                   arc_reach=arc_reach)
        out = follow_indentation(solver, solver.start(), controls, max_depth=max_depth, retract_to=retract_to,
                                 progress=progress,
                                 snapshot=solver.snapshot(dump_path) if dump_path else None,
                                 checkpoint=checkpoint, key=key, checkpoint_every=checkpoint_every)
        out.update(atoms=s.atoms, x_axis=float(s.x_axis), box_length=s.box_length, solver_counts=solver.counts(),
                   centers=[tuple(float(v) for v in s.center(d)) for d in out["curve"]["depth"]])
    out.update(critical_strain=compressed.critical_strain, compression_from_cache=from_cache,
               compression_force_evaluations=compressed.force_evaluations)
    return out


def fem_pull_off(Gs, lam_s, Gf, lam_f, h, L, H, R, law, strain, *, n_waves, max_depth, initial_gap=6.0,
                 retract_to=None,
                 controls: PathControls | None = None, contact_edge_gap=None, contact_half_width=None,
                 gap_function=None, wrinkle_mesh=None, seed_amplitude=1e-3, cache_dir=None, progress=None, vtu_dir=None,
                 checkpoint=None, checkpoint_every=300.0, keep_surfaces=True) -> dict:
    """The FEM pull-off path of the bilayer compressed to ``strain`` (`fem.pulloff.wrinkled_indentation`)
    through the driver (its Newton settings `fem.pulloff.newton_options`):
    :func:`follow_indentation`'s record plus ``wrinkle_state``, ``x_axis``,
    ``centers``, ``dofs``, ``compression_newton_iterations`` and the solver's counts.
    ``checkpoint``: the path is saved there and resumed from it (keyed by the parameters)."""
    from fem.pulloff import wrinkled_indentation

    from fem_vs_lattice.paths.fem_indentation import FemIndentation

    controls = controls or depth_controls("fem", Gs, getattr(law, "gamma", None), R)
    controls.check()
    problem, start, wrinkle, parameters, cell = wrinkled_indentation(
        Gs, lam_s, Gf, lam_f, h, L, H, R, law, strain, n_waves=n_waves, initial_gap=initial_gap,
        gap_function=gap_function, seed_amplitude=seed_amplitude, wrinkle_mesh=wrinkle_mesh,
        cache_dir=cache_dir, progress=progress and (lambda info: print(f"compression: {info}", file=sys.stderr)))
    solver = FemIndentation(problem, contact_edge_gap=contact_edge_gap, contact_half_width=contact_half_width,
                            keep_surfaces=keep_surfaces)
    if progress is not None:
        print(f"FEM pull-off: {problem.solver.n_unknowns:,} unknowns", file=sys.stderr, flush=True)
    first = solver.measure(start, 0, problem.solver.unstable_directions(start))
    out = follow_indentation(solver, first, controls, max_depth=max_depth, retract_to=retract_to, progress=progress,
                             snapshot=solver.snapshot(vtu_dir) if vtu_dir else None, checkpoint=checkpoint,
                             key=dict(parameters, n_unknowns=problem.solver.n_unknowns),
                             checkpoint_every=checkpoint_every)
    y0 = wrinkle["surface_top"] + initial_gap + R
    out.update(wrinkle_state=wrinkle, x_axis=problem.x_axis, dofs=problem.solver.n_unknowns,
               centers=[(problem.x_axis, y0 - d) for d in out["curve"]["depth"]],
               compression_newton_iterations=cell.info["newton_iterations"], solver_counts=solver.counts(),
               min_J=min(out["curve"]["min_J"]))
    return out
