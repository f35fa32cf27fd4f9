"""Scene `pulloff`: adhesion of a wrinkled surface (paper Sec. 5, Figs. 4-6), both solvers.

Each run makes two paths with the same solver and the same settings: the bilayer compressed to
``strain`` (wrinkled) and the same bilayer at strain 0 (flat reference); each is indented by the
rigid adhesive cylinder and retracted past pull-off. From each solver's raw output (force-depth
curve with the solver's jump marks, top surface points and indenter centre at every step)
everything else is measured here, once, for both:

* contact segments: maximal runs of surface points whose gap to the indenter
  (`adhesion.gap_to_cylinder`) is below the contact edge gap of the adhesion law
  (`contact.contact_edge_gap`), ends interpolated (`contact.contact_segments`);
* force jumps: every step the solver marked as a jump, with its size (force after - before), the
  contact segments before and after, and which segment disappeared (a wrinkle detached) or
  appeared (a wrinkle snapped into contact);
* pull-off: the most tensile force on retraction (`paths.measures.pull_off_index`), and
  ``normalized_pull_off`` = wrinkled / flat.

The lattice may be graded (``coarsest_spacing`` above 1, ``fine_rows``, ``transition_rows``;
`lattice.builders.Grading`) as in the `jkr` scene: the film and the substrate's top rows at
spacing 1 over the whole cell, bands of doubling spacing below, compressed and indented by Newton
(the hanging nodes tied). The coarsest spacing must divide L: the paper's 2022 = 2 x 1011 allows
2 only; 2032 = 127 x 16 allows up to 16 (L over Eq. 3's wavelength: 25.1, 2022's 25.0).
"""
from __future__ import annotations

import os

import numpy as np

from fem_vs_lattice import artefacts, store
from fem_vs_lattice.physics.adhesion import gap_to_cylinder, lattice_adhesion_law
from fem_vs_lattice.physics.contact import contact_edge_gap, contact_segments, max_contact_half_width, still_attached
from fem_vs_lattice.paths.indentation import (depth_controls, fem_pull_off, lattice_compression, lattice_pull_off,
                                               print_progress, step_counts)
from fem_vs_lattice.paths.measures import pull_off_index
from fem_vs_lattice.physics.references import wrinkle_wavelength
from fem_vs_lattice.scenes.parameters import (adhesion_parameters, bilayer_atoms, bilayer_parameters, check_adhesion,
                                               check_grading, grading_parameters, grading_record, lattice_grading)
from fem_vs_lattice.scenes.base import NoResult, Parameter, Scene, SceneError


def check_parameters(solver, p):
    """Rules between parameters that a single parameter's range cannot say (`Scene.rules`)."""
    if p["h"] >= p["H"]:
        raise SceneError(f"film thickness h = {p['h']} must be smaller than the body height "
                         f"H = {p['H']}")
    if not 0 <= p["strain"] < 0.5:
        raise SceneError(f"strain must be in [0, 0.5) (compressive), got {p['strain']}")
    check_adhesion(p)
    start, depth = p["initial_gap"], p["max_depth"]
    if p["protocol"] == "published":
        gap = published_start_gap(_estimated_rise(p))
        if not 0 < gap < PUBLISHED["travel"]:
            raise SceneError(f"protocol=published replays the published cell's history (H = 1000: "
                             f"6 + 102 above the flat surface, travel {PUBLISHED['travel']:g}); on "
                             f"H = {p['H']} the indenter would start about {gap:.0f} above the "
                             f"crest (from the homogeneous rise), so never touch or start inside it: "
                             f"use the default protocol")
        start, depth = _published_path(gap, p["rc"])[:2]
    if solver == "lattice":
        from lattice.indent import MIN_RADIUS
        from lattice.pulloff import cell_arc

        if not p["min_step"] <= p["depth_step"] <= p["max_step"]:
            raise SceneError(f"depth steps must satisfy min_step <= depth_step <= max_step, got "
                             f"{p['min_step']}, {p['depth_step']}, {p['max_step']}")
        if p["R"] < MIN_RADIUS:
            raise SceneError(f"indenter radius R = {p['R']:g} is too small for the lattice: need "
                             f"R >= {MIN_RADIUS:g} lattice spacings")
        cell_arc(p["R"], p["rc"], start, depth, p["L"] * (1.0 - p["strain"]), arc_reach=p["arc_reach"])
        check_grading(p, [p["H"] - p["h"], p["h"]], p["rc"] + max(0.0, depth - start), periodic_x=True)


#: the published input's indentation (h = 4, strain 0.1, R = 2000, cell 2022 x 1000): the
#: indenter's lowest point starts 6 above the undeformed flat surface and is lifted by 102 before
#: the cell is compressed to 0.1 (25 increments of 0.004); then 150 increments of 0.1 down and
#: 275 up, relaxing at each. The driver follows the same quasi-static path with its own steps.
PUBLISHED = {"above_flat": 6.0, "lift": 102.0, "strain": 0.1, "travel": 15.0, "retraction": 27.5}


def published_start_gap(crest_rise):
    """The published start gap above the highest crest: 6 + 102 above the flat surface, less the
    rise ``crest_rise`` of the highest crest of the cell compressed to the published strain. Every
    strain (the flat reference too) starts this far above its own highest crest."""
    return PUBLISHED["above_flat"] + PUBLISHED["lift"] - crest_rise


def _estimated_rise(p):
    """The top's rise at the published strain if the cell stayed flat (the substrate's
    homogeneous lateral stretch, `references.uniaxial_plane_strain`): the rule's estimate."""
    from fem_vs_lattice.physics.references import uniaxial_plane_strain

    t = uniaxial_plane_strain(p["Gs"], p["lam_s"], 1.0 - PUBLISHED["strain"])["lateral_stretch"]
    return p["H"] * (t - 1.0)


def protocol(p, crest_rise):
    """(initial_gap, max_depth, retract_to, published_start) of the scene's ``protocol``: the
    parameters' own (retraction past pull-off; ``published_start`` None), or the published one
    (`PUBLISHED`; ``crest_rise()`` gives the rise of this bilayer's highest crest at the published
    strain, from its compressed cell). The published start gap is inside the adhesion's reach rc
    (the compression raises the crest towards the indenter): the path then starts rc above the
    crest, out of reach, and approaches the published start quasi-statically (the stand-in for
    the rise under compression, taken on the compressed cell), then travels and retracts as the
    published input does; ``published_start`` is the depth at which that history begins."""
    if p["protocol"] == "default":
        return p["initial_gap"], p["max_depth"], None, None
    gap = published_start_gap(crest_rise())
    if not 0 < gap < PUBLISHED["travel"]:
        raise NoResult(f"the published protocol starts the indenter {gap:.3g} above the highest "
                       f"crest of this cell at strain {PUBLISHED['strain']}: it needs a start "
                       f"between 0 and the travel {PUBLISHED['travel']:g} (the published cell, "
                       f"H = 1000, gives a few)")
    return _published_path(gap, p["rc"])


def _published_path(gap, rc):
    """`protocol`'s tuple of the published history from the start ``gap`` above the highest
    crest: the path starts max(gap, rc) above it."""
    start = max(gap, rc)
    lead = start - gap
    return start, lead + PUBLISHED["travel"], lead + PUBLISHED["travel"] - PUBLISHED["retraction"], lead


def retraction_end(start, name):
    """Where the path ``name`` ("wrinkled" or "flat") retracts to under `protocol`'s ``start``:
    the wrinkled path to the protocol's end (None: past pull-off), the flat reference always past
    its pull-off. The flat pull-off does not depend on how hard the indenter was pressed (the
    JKR unloading branch is one curve): the eps and strain sweeps' flat paths on the paper's cell,
    at the default travel and under the published protocol
    (reports/data/pulloff-eps-sweep-fem*.json), agree to 1e-5 of the force. The published
    retraction of 27.5 can end before the flat lets go (at eps 0.5 both are near depth -8), and
    the flat reference is not what the protocol is about."""
    return start[2] if name == "wrinkled" else None


def protocol_record(p, gap, max_depth, published_start, wrinkled):
    """What the record states of the protocol: the start gap above the highest crest (the
    published one, and where the path started if that was inside the adhesion's reach), the
    deepest point below the crest, the largest compressive force and the largest contact
    half-width (of the wrinkled path, ``wrinkled``: `measure_path`'s)."""
    record = {"name": p["protocol"], "start_gap": gap - (published_start or 0.0),
              "deepest_below_crest": max_depth - gap,
              "largest_compressive_force": max(wrinkled["curve"]["force"]),
              "largest_contact_half_width": max_contact_half_width(wrinkled)}
    if published_start:
        record.update(path_start_gap=gap, published_start_depth=published_start)
    return record


def problem_size(solver, p):
    """Atoms of the lattice's periodic bilayer, uniform or graded (`parameters.bilayer_atoms`; the
    indenter's left out); {} for the FEM."""
    return {"atoms": bilayer_atoms(p, p["H"])} if solver == "lattice" else {}


def _overlaps(a, b):
    return a[0] <= b[1] and b[0] <= a[1]


def describe_jumps(curve, contacts, x_axis):
    """Every marked jump: depth before/after, size, phase, contact segments before and after,
    the segment that disappeared (index into the segments before, ordered along x; None if none
    did) and the one that appeared (index into the segments after)."""
    out = []
    for i in np.flatnonzero(curve["jump"]):
        before, after = contacts[i - 1], contacts[i]
        gone = [k for k, s in enumerate(before) if not any(_overlaps(s, t) for t in after)]
        new = [k for k, t in enumerate(after) if not any(_overlaps(s, t) for s in before)]
        out.append({
            "phase": curve["phase"][i], "depth_before": curve["depth"][i - 1],
            "depth": curve["depth"][i], "force_before": curve["force"][i - 1],
            "force_after": curve["force"][i], "size": curve["force"][i] - curve["force"][i - 1],
            "n_contacts_before": len(before), "n_contacts_after": len(after),
            "detached": gone[0] if gone else None,
            "detached_x": (float(np.mean(before[gone[0]])) - x_axis) if gone else None,
            "attached": new[0] if new else None,
            "attached_x": (float(np.mean(after[new[0]])) - x_axis) if new else None,
        })
    return out


def measure_path(raw, R, edge_gap):
    """Contacts, jumps and pull-off of one path. ``raw``: ``depth``, ``force``, ``phase``,
    ``jump`` (lists), ``surfaces`` (per step ``x``, ``y``), ``centers`` (per step), ``x_axis``."""
    contacts = []
    for surf, center in zip(raw["surfaces"], raw["centers"]):
        pts = np.column_stack([surf["x"], surf["y"]])
        gap = gap_to_cylinder(pts, np.asarray(center, dtype=float), R)[0]
        contacts.append(contact_segments(pts[:, 0], gap, edge_gap))
    curve = {k: [v if isinstance(v, str) else (bool(v) if k == "jump" else float(v))
                 for v in raw[k]] for k in ("depth", "force", "phase", "jump")}
    curve["contacts"] = contacts
    curve["n_contacts"] = [len(c) for c in contacts]
    i = pull_off_index(curve["force"], curve["phase"])
    pull_off_surface = {k: [float(v) for v in raw["surfaces"][i][k]] for k in ("x", "y")}
    return {"pull_off_force": -curve["force"][i], "pull_off_depth": curve["depth"][i],
            "pull_off_contacts": contacts[i], "max_contacts": max(curve["n_contacts"]),
            "force_jumps": describe_jumps(curve, contacts, raw["x_axis"]), "curve": curve,
            "x_axis": raw["x_axis"], "start_surface": {k: [float(v) for v in raw["surfaces"][0][k]]
                                                       for k in ("x", "y")},
            "pull_off_surface": pull_off_surface}


def _summarise(p, wrinkled, flat, start):
    """The scene's result of its two measured paths; ``start``: `protocol`'s tuple."""
    gap, max_depth, _, published_start = start
    law = lattice_adhesion_law(p["eps"], p["sigma"], p["rc"])
    edge = contact_edge_gap(law)
    w, f = measure_path(wrinkled, p["R"], edge), measure_path(flat, p["R"], edge)
    for name, m in (("wrinkled", w), ("flat", f)):
        if m["max_contacts"] == 0:
            raise NoResult(f"no contact reached on the {name} path: the indenter went to depth "
                           f"{max(m['curve']['depth']):.3g} (max_depth = {p['max_depth']:g}) and "
                           f"never touched the surface; raise max_depth (it must exceed initial_gap)")
        attached = still_attached(m)
        if attached:
            raise NoResult(f"the {name} path's {attached}"
                           + (f"; the published protocol retracts {PUBLISHED['retraction']:g} only"
                              if p.get("protocol") == "published" else ""))
    if not f["pull_off_force"] > 0:
        raise NoResult(f"the flat reference did not pull off under tension (most tensile "
                           f"retraction force {-f['pull_off_force']:.4g}): no normalisation")
    return {**{k: w[k] for k in ("pull_off_force", "pull_off_depth", "pull_off_contacts",
                                 "max_contacts", "force_jumps", "curve", "x_axis",
                                 "start_surface", "pull_off_surface")},
            "flat_pull_off_force": f["pull_off_force"],
            "normalized_pull_off": w["pull_off_force"] / f["pull_off_force"],
            "flat": {k: f[k] for k in ("pull_off_force", "pull_off_depth", "pull_off_contacts",
                                       "force_jumps", "curve", "x_axis")},
            "gamma_predicted": law.gamma, "contact_edge_gap": edge,
            "protocol": protocol_record(p, gap, max_depth, published_start, w),
            "checks": [f"contact reached on both paths (up to {w['max_contacts']} contacts on the "
                       f"wrinkled one)", "flat path pulled off under tension",
                       "both paths complete: approach to max_depth and retraction until the indenter "
                       "let go, every point a stable equilibrium"]}


def _paths(p):
    """(name, strain) of the paths to run: at strain 0 the wrinkled path is the flat one."""
    return (("wrinkled", p["strain"]), ("flat", 0.0)) if p["strain"] > 0 else (("flat", 0.0),)


def _plain(obj):
    """JSON-ready copy of a solver's raw path (numpy arrays and scalars to lists and numbers)."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_plain(v) for v in obj]
    return obj.item() if isinstance(obj, np.generic) else obj


def _path_key(p, strain, settings):
    """The parameters a path depends on, the cell's strain replaced by the path's own (the FEM's
    ``n_waves`` stays in the flat path's: its mesh has ``cells_per_wavelength`` per wave)."""
    return dict(p, strain=strain, **({"settings": settings} if settings else {}))


def _path_file(solver, p, name, strain, settings=None, suffix=".json"):
    """File of one path in the path cache (`_cached_path`); ``suffix`` ".checkpoint" names the
    FEM's record of the path so far, from which an interrupted path resumes."""
    key = store.run_key("pulloff-path", solver, _path_key(p, strain, settings))
    return os.path.join(store.folder(store.PATHS), f"{solver}-{name}-{key}{suffix}")


def _checkpoint(solver, p, name, strain, settings=None):
    """The checkpoint beside the path's file (`_path_file`), None where the run may not
    checkpoint (`store.may_checkpoint`)."""
    return _path_file(solver, p, name, strain, settings, suffix=".checkpoint") if store.may_checkpoint() else None


def _cached_path(solver, p, name, strain, compute, settings=None):
    """(raw path, size) of one path, computed by ``compute()`` or taken from the path cache.

    A path depends on the parameters with the cell's ``strain`` replaced by the path's own, so
    the flat reference (strain 0) of every point of a strain sweep is the same path, computed
    once; and a point interrupted between its two paths keeps the one it finished. Keyed like
    the run cache (parameters and the solver's code version), in its folder. A run that writes
    artefacts (``--artefacts``) recomputes its paths, because the files come from the solver.
    ``settings``: solver settings that are not scene parameters (e.g. the FEM mesh of a ladder
    rung), part of the key."""
    key_params = _path_key(p, strain, settings)
    file = _path_file(solver, p, name, strain, settings)

    def run():
        path, size = _plain(compute())
        return {"solver": solver, "params": key_params, "run": path, "size": size}
    record, hit = store.cached(file, lambda r: r.get("params") == key_params and "run" in r and "size" in r,
                               run, reuse=artefacts.folder() is None)
    return record["run"], dict(record["size"], path_from_cache=hit)


def _run_lattice(p):
    controls = depth_controls("lattice", p["Gs"], lattice_adhesion_law(p["eps"], p["sigma"], p["rc"]).gamma,
                              p["R"], initial=p["depth_step"], tolerance=p["min_step"], max=p["max_step"],
                              max_force_change=p["force_change"], max_force_deviation=p["force_deviation"],
                              jump_force=p["force_deviation"], pull_off_tolerance=p["pulloff_step"])

    bilayer = tuple(p[k] for k in ("Gs", "lam_s", "Gf", "lam_f", "h", "L", "H"))
    grading = lattice_grading(p)

    def crest_rise():
        cell = lattice_compression(*bilayer, PUBLISHED["strain"], force_tolerance=1e-6, grading=grading,
                                   cache_dir=store.folder(store.LATTICE_CELLS))[0]
        return float(cell.positions[:, 1].max()) - p["H"]

    start = protocol(p, crest_rise)
    gap, max_depth, _, _ = start

    def path(name, strain):
        out = lattice_pull_off(*bilayer, *(p[k] for k in ("R", "eps", "sigma", "rc")), strain,
                               initial_gap=gap, max_depth=max_depth, retract_to=retraction_end(start, name),
                               controls=controls,
                               force_tolerance=p["ftol"], min_style=p["min_style"],
                               cache_dir=store.folder(store.LATTICE_CELLS),
                               progress=print_progress(f"pulloff/lattice/{name}"),
                               dump_path=artefacts.path(f"pulloff-lattice-{name}.dump"),
                               checkpoint=_checkpoint("lattice", p, name, strain), grading=grading,
                               arc_reach=p["arc_reach"])
        c, counts = out["curve"], out["solver_counts"]
        run = dict(depth=c["depth"], force=c["force"], phase=c["phase"], jump=c["jump"],
                   surfaces=out["surfaces"], centers=out["centers"], x_axis=out["x_axis"])
        return run, {"atoms": out["atoms"], "force_evaluations": counts["evaluations"],
                     "factorizations": counts["factorizations"], **step_counts(out),
                     "compression_from_cache": out["compression_from_cache"],
                     "compression_force_evaluations_when_computed": out["compression_force_evaluations"],
                     "critical_strain": out["critical_strain"], "box_length": out["box_length"],
                     "wall_time_s": out["wall_time_s"], "cpu_time_s": out["cpu_time_s"]}

    runs, size = {}, {}
    for name, strain in _paths(p):
        runs[name], size[name] = _cached_path("lattice", p, name, strain, lambda: path(name, strain))
    runs.setdefault("wrinkled", runs["flat"])
    size.update(atoms=size["flat"]["atoms"], grading=grading_record(grading, p["H"]))
    return _summarise(p, runs["wrinkled"], runs["flat"], start), size


def run_fem(p, wrinkle_mesh=None, depth_steps=None):
    """The FEM's (result, size) for the resolved parameters ``p``; ``wrinkle_mesh``: options of
    the FEM's cell mesh (:mod:`fem.pulloff`) over the scene's ``cells_per_wavelength``, for the
    error ladder; ``depth_steps``: fields of the path's
    :class:`~fem_vs_lattice.paths.continuation.PathControls` over
    `paths.indentation.depth_controls`, for studies that must step coarser than the scene (a
    deep travel)."""
    law = lattice_adhesion_law(p["eps"], p["sigma"], p["rc"])
    folder = artefacts.folder()
    # the seed's wave count; the compression then picks the pattern it reaches
    n_waves = p["n_waves"] or max(1, int(round(p["L"] / wrinkle_wavelength(p["h"], p["Gs"], p["Gf"]))))
    mesh = {"cells_per_wavelength": p["cells_per_wavelength"], **(wrinkle_mesh or {})}
    controls = depth_controls("fem", p["Gs"], law.gamma, p["R"], **(depth_steps or {}))
    settings = {k: v for k, v in (("wrinkle_mesh", wrinkle_mesh), ("depth_steps", depth_steps)) if v}

    def crest_rise():
        from fem.pulloff import wrinkled_state

        cell = wrinkled_state(*(p[k] for k in ("Gs", "lam_s", "Gf", "lam_f", "h", "L", "H")),
                              PUBLISHED["strain"], n_waves=n_waves, wrinkle_mesh=mesh,
                              cache_dir=store.folder(store.FEM_CELLS))
        return float(np.max(cell.info["surface_y"])) - p["H"]

    start = protocol(p, crest_rise)
    gap, max_depth, _, _ = start

    def path(name, strain):
        out = fem_pull_off(
            *(p[k] for k in ("Gs", "lam_s", "Gf", "lam_f", "h", "L", "H", "R")), law, strain,
            n_waves=n_waves, initial_gap=gap, max_depth=max_depth, retract_to=retraction_end(start, name),
            controls=controls,
            contact_edge_gap=contact_edge_gap(law), gap_function=gap_to_cylinder, wrinkle_mesh=mesh,
            cache_dir=store.folder(store.FEM_CELLS), progress=print_progress(f"pulloff/fem/{name}"),
            vtu_dir=folder and os.path.join(folder, f"pulloff-fem-{name}"),
            # a path that writes artefacts is run whole (see _cached_path)
            checkpoint=_checkpoint("fem", p, name, strain, settings))
        c, counts = out["curve"], out["solver_counts"]
        run = dict(depth=c["depth"], force=c["force"], phase=c["phase"], jump=c["jump"],
                   surfaces=out["surfaces"], x_axis=out["x_axis"], centers=out["centers"])
        return run, dict(dofs=out["dofs"], newton_iterations=int(sum(c["iterations"])),
                         compression_newton_iterations=out["compression_newton_iterations"],
                         evaluations=counts["evaluations"], factorizations=counts["factorizations"],
                         **step_counts(out), wall_time_s=out["wall_time_s"], cpu_time_s=out["cpu_time_s"],
                         n_waves=n_waves, compression_continued_from=out["wrinkle_state"]["continued_from"])

    runs, size = {}, {}
    for name, strain in _paths(p):
        runs[name], size[name] = _cached_path("fem", p, name, strain, lambda: path(name, strain),
                                              settings=settings)
    runs.setdefault("wrinkled", runs["flat"])
    size["dofs"] = size["flat"]["dofs"]
    return _summarise(p, runs["wrinkled"], runs["flat"], start), size


PULLOFF = Scene(
    name="pulloff",
    doc="Wrinkled bilayer (compressed periodic cell) indented and pulled off by a large adhesive "
        "cylinder, and the same bilayer flat: pull-off, normalised pull-off, force jumps, contacts.",
    parameters=(
        *bilayer_parameters(h=4),
        Parameter("L", 2022, "r0", "periodic cell length (reference)", kind=int, minimum=0),
        Parameter("H", 1000, "r0", "body height", kind=int, minimum=0),
        Parameter("R", 2000.0, "r0", "indenter radius", minimum=0),
        *adhesion_parameters(eps=0.1),
        Parameter("strain", 0.1, "", "compressive strain of the wrinkled cell (0 = flat)"),
        Parameter("initial_gap", 6.0, "r0", "start gap above the highest surface point", minimum=0),
        Parameter("max_depth", 12.0, "r0", "deepest indenter travel from the start", minimum=0),
        Parameter("protocol", "default", "", "indentation protocol: default (start initial_gap above "
                  "the highest crest, travel max_depth, retract past pull-off) or published (the "
                  "published input's history for its cell: the start gap of 6 + 102 above the flat "
                  "surface less the crest's rise at strain 0.1, kept for every strain, reached by an "
                  "approach from rc above the crest where it is within rc; then 15 down, 27.5 up, "
                  "the flat reference up past its pull-off; initial_gap and max_depth unused)", kind=str,
                  choices=("default", "published")),
        Parameter("cells_per_wavelength", 16, "", "FEM cell mesh: x intervals per wrinkle "
                  "wavelength along the whole top (P2, two element rows through the film). At the "
                  "paper's size 16 moves the normalized pull-off by 0.2 % or less against 32 at "
                  "eps 0.1-0.25 and by 0.55 % at eps 0.5, at half the unknowns "
                  "(reports/data/pulloff-paper-mesh.json); a small cylinder (R = 30, "
                  "contact a few units wide) and a stiffer film need more: the cross-check scenes "
                  "use 32, Gf/Gs = 1000 64", kind=int, minimum=3, solvers=("fem",)),
        Parameter("n_waves", 0, "", "FEM cell: wrinkles the compression is seeded with; 0 = L "
                  "over Eq. 3's wavelength, rounded (the lattice seeds its own critical mode: the "
                  "FEM on the lattice's count compares like with like)", kind=int, minimum=-1,
                  solvers=("fem",)),
        Parameter("depth_step", 0.25, "r0", "first depth step (adaptive after)", minimum=0,
                  solvers=("lattice",)),
        Parameter("min_step", 0.01, "r0", "smallest depth step, to which the end of a branch "
                  "(a wrinkle or site letting go) is located", minimum=0,
                  solvers=("lattice",)),
        Parameter("pulloff_step", 0.01, "r0", "smallest depth step at a branch end that may set the "
                  "pull-off (retraction, tensile, the most tensile point so far), where min_step is "
                  "coarser: a path at min_step 0.1 locates the pull-off's snap to this", minimum=0,
                  solvers=("lattice",)),
        Parameter("max_step", 0.5, "r0", "largest depth step", minimum=0, solvers=("lattice",)),
        Parameter("arc_reach", 50.0, "r0", "height above its lowest particle up to which the indenter "
                  "arc is kept (the published input's 50; more where the travel needs it, less where "
                  "the periodic cell caps it); a run whose surface rises to within rc of the arc's "
                  "end refuses and names this", minimum=0, solvers=("lattice",)),
        Parameter("force_change", 2.0, "e/r0", "largest force change in one step", minimum=0,
                  solvers=("lattice",)),
        Parameter("force_deviation", 0.1, "e/r0", "largest departure of the force from its "
                  "linear trend in one step (and the jump it marks at the smallest step)", minimum=0,
                  solvers=("lattice",)),
        Parameter("ftol", 1e-4, "e/r0", "minimiser tolerance on the largest force component "
                  "(indentation; the compression uses 1e-6)", minimum=0, solvers=("lattice",)),
        Parameter("min_style", "newton", "", "depth steps' minimiser: newton (Hessian of lattice "
                  "and indenter pairs on LAMMPS forces, CG where it fails) or cg (CG, then FIRE)",
                  kind=str, choices=("newton", "cg"), solvers=("lattice",)),
        *grading_parameters("rows of spacing 1 from the top (film included)"),
    ),
    result_keys=("pull_off_force", "flat_pull_off_force", "normalized_pull_off", "force_jumps",
                 "curve"),
    runners={"lattice": _run_lattice, "fem": run_fem},
    rules=check_parameters,
    size=problem_size,
)
