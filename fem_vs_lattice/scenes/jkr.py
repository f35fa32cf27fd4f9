"""Scene `jkr`: cylindrical (2D) JKR adhesion of a rigid cylinder of particles on a neo-Hookean
substrate (paper Sec. 4, Fig. 3), both solvers.

The lattice feels the Lennard-Jones particles themselves; the FEM feels the distributed traction
derived from the lattice's own structure (`adhesion.lattice_adhesion_law`), whose depth is the
predicted adhesion energy gamma. Contact half-width, pull-off and the Eq. 4 fit are measured here,
identically for both solvers.

The lattice may be graded (`lattice.builders.Grading`; parameters ``coarsest_spacing`` above 1,
``fine_rows``, ``transition_rows``): the spacing-1 lattice in the top ``fine_rows`` rows over the
whole width L, bands of doubling spacing below. The fine band is rows only, so it holds the
contact zone and the surface on either side at any half-width; its depth is the one choice.
"""
from __future__ import annotations

from dataclasses import asdict

import numpy as np

from fem_vs_lattice import artefacts, store
from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
from fem_vs_lattice.physics.contact import contact_edge_gap, contact_half_width
from fem_vs_lattice.paths.indentation import (depth_controls, fem_indentation, lattice_indentation, print_progress,
                                               step_counts)
from fem_vs_lattice.paths.measures import pull_off_index
from fem_vs_lattice.physics.references import fit_jkr_gamma, jkr_pull_off_contact_radius, jkr_pull_off_force
from fem_vs_lattice.scenes.parameters import (adhesion_parameters, check_adhesion, check_grading,
                                               grading_parameters, grading_record, lattice_grading)
from fem_vs_lattice.scenes.base import NoResult, Parameter, Scene, SceneError


def check_parameters(solver, p):
    """Rules between the parameters (`Scene.rules`): the adhesion scenes' own
    (`parameters.check_adhesion`); the lattice's block rules (`lattice.indent.check_block`:
    even L, R, depth of H, the interacting arc inside the block); for a graded lattice Newton
    only (`lattice.relax.check_min_style`: LAMMPS's minimisers cannot keep the hanging nodes
    tied), the fine band deep enough and a layout that fits (`parameters.check_grading`)."""
    check_adhesion(p)
    if solver == "lattice":
        from lattice.indent import check_block

        check_block(p["R"], p["sigma"], p["rc"], p["L"], p["H"], p["initial_gap"], p["max_depth"])
        check_grading(p, [p["H"]], p["rc"] + max(0.0, p["max_depth"] - p["initial_gap"]))


def problem_size(solver, p):
    """Atoms of the lattice's block, uniform or graded (the indenter's few hundred left out; a
    graded block is built to count them: numpy, far cheaper than any run); {} for the FEM."""
    if solver != "lattice":
        return {}
    grading = lattice_grading(p)
    if grading is None:
        return {"atoms": (p["L"] + 1) * (p["H"] + 1)}
    from lattice.builders import Material, graded_block

    return {"atoms": graded_block(p["L"], p["H"], Material(p["G"], p["lam"]), grading).n_atoms}


def contact_checks(depth, radii, max_depth):
    """The checks an indentation result needs: contact was reached (else `NoResult`, with the
    depth reached and what to change). Returns the checks' descriptions."""
    a = np.asarray(radii, dtype=float)
    if not np.any(a > 0):
        raise NoResult(f"no contact reached: the indenter went to depth {max(depth):.3g} "
                       f"(max_depth = {max_depth:g}) and never touched the surface, so there is no "
                       f"pull-off to report; raise max_depth (it must exceed initial_gap)")
    k = int(np.argmax(a))
    return [f"contact reached: largest contact half-width {a[k]:.4g} at depth {depth[k]:.4g}",
            "path complete: approach to max_depth and retraction past pull-off, every point a "
            "stable equilibrium"]


def depth_weights(curve):
    """Each point's share of its branch's depth travel (half the distance to each neighbour on
    its branch): the weights that make a fit over an adaptive path the fit of equal depth
    increments, the paper's sampling (its indenter moves 0.05 per relaxation)."""
    depth, phase = np.asarray(curve["depth"]), np.asarray(curve["phase"])
    w = np.zeros(len(depth))
    for name in ("approach", "retraction"):
        idx = np.flatnonzero(phase == name)
        half = 0.5 * np.abs(np.diff(depth[idx]))
        w[idx[:-1]] += half
        w[idx[1:]] += half
    return w


def depth_weighted_gamma_fit(result, G, R):
    """gamma from Eq. 4 fitted to the in-contact points (a > 0) of both branches, each weighted by
    its share of the depth travel (`depth_weights`): the project's headline gamma, whatever depths
    the path's adaptive steps chose. The plain fit (``gamma_fit``, every point alike) follows
    them: a path that puts more points near the end of each tooth of the lattice's sawtooth moves
    it (the paths benchmark's ``lattice-jkr-*`` cases and the report's JKR radius table)."""
    c = result["curve"]
    a, P = np.asarray(c["contact_radius"]), np.asarray(c["force"])
    on = a > 0
    return fit_jkr_gamma(a[on], P[on], G, R, depth_weights(c)[on]) if on.sum() >= 3 else None


def branch_gamma_fits(result, G, R):
    """gamma from Eq. 4 fitted separately to the in-contact points (a > 0) of approach and of
    retraction, weighted as the headline fit (`depth_weights`). An ideal reversible interface
    gives the same gamma on both; contact-edge pinning (lattice trapping) lowers it on approach
    and raises it on retraction. Returns {"approach", "retraction"}."""
    c = result["curve"]
    a, P, phase = np.asarray(c["contact_radius"]), np.asarray(c["force"]), np.asarray(c["phase"])
    w = depth_weights(c)
    fits = {}
    for name in ("approach", "retraction"):
        on = (phase == name) & (a > 0)
        fits[name] = fit_jkr_gamma(a[on], P[on], G, R, w[on]) if on.sum() >= 3 else None
    return fits


def _summarise(p, depth, force, phase, radii, jumps):
    law = lattice_adhesion_law(p["eps"], p["sigma"], p["rc"])
    i = pull_off_index(force, phase)
    checks = contact_checks(depth, radii, p["max_depth"])
    a, P = np.asarray(radii), np.asarray(force)
    touching = a > 0
    gamma_fit = fit_jkr_gamma(a[touching], P[touching], p["G"], p["R"]) if touching.sum() >= 3 else None
    result = {
        "pull_off_force": float(-P[i]),
        "pull_off_depth": float(depth[i]),
        "pull_off_contact_radius": float(a[i]),
        "gamma_predicted": law.gamma,
        "gamma_fit": gamma_fit,
        "eq5_pull_off_force": jkr_pull_off_force(p["G"], p["R"], law.gamma),
        "eq6_pull_off_contact_radius": jkr_pull_off_contact_radius(p["G"], p["R"], law.gamma),
        "contact_edge_gap": contact_edge_gap(law),
        "jumps": jumps,
        "curve": {"depth": [float(d) for d in depth], "force": [float(f) for f in P],
                  "contact_radius": [float(r) for r in a], "phase": list(phase)},
        "checks": checks,
    }
    result["gamma_fit_depth_weighted"] = depth_weighted_gamma_fit(result, p["G"], p["R"])
    return result


def run_lattice(p, *, controls=None, registry_shift=0.0, dump_path="default", progress="default"):
    """The lattice run of resolved scene parameters ``p``
    (`paths.indentation.lattice_indentation`); ``controls``: the path's step settings,
    ``registry_shift``: of `lattice.indent.IndentationSession`, ``dump_path``: a LAMMPS dump of
    the headline states (default: the artefacts folder's, if any). Returns (result, size, raw
    record); size states the grading (None: the uniform lattice) and its bands."""
    grading = lattice_grading(p)
    out = lattice_indentation(
        p["G"], p["lam"], p["R"], p["eps"], p["sigma"], p["rc"], p["L"], p["H"],
        initial_gap=p["initial_gap"], max_depth=p["max_depth"], controls=controls,
        force_tolerance=p["ftol"], registry_shift=registry_shift, min_style=p["min_style"],
        contact_half_width=contact_half_width, grading=grading,
        dump_path=artefacts.path("jkr-lattice.dump") if dump_path == "default" else dump_path,
        progress=print_progress("jkr/lattice") if progress == "default" else progress,
        checkpoint=store.checkpoint_file("jkr", "lattice", dict(p, registry_shift=registry_shift,
                                                               controls=controls and asdict(controls))))
    c, counts = out["curve"], out["solver_counts"]
    result = _summarise(p, c["depth"], c["force"], c["phase"], c["contact_radius"], out["jumps"])
    size = {"atoms": out["atoms"],
            "grading": grading_record(grading, p["H"]),
            "force_evaluations": counts["evaluations"],
            "factorizations": counts["factorizations"], **step_counts(out)}
    return result, size, out


def run_fem(p, law=None, *, controls=None, mesh=None, formulation="mixed", degree=2, vtu_dir="default",
            progress="default"):
    """The FEM run of resolved scene parameters ``p`` (`paths.indentation.fem_indentation`);
    ``law`` replaces the registry-averaged adhesion law (the contact definition and Eqs. 5-6 keep
    the averaged one); ``controls``: the path's step settings; ``mesh``, ``formulation``,
    ``degree``: of `fem.indent.indentation_problem`; ``vtu_dir``: VTU files of the headline
    states (default: the artefacts folder, if any). Returns (result, size, raw record)."""
    averaged = lattice_adhesion_law(p["eps"], p["sigma"], p["rc"])
    out = fem_indentation(
        p["G"], p["lam"], p["R"], law or averaged, p["L"], p["H"], initial_gap=p["initial_gap"],
        max_depth=p["max_depth"], mesh=mesh, formulation=formulation, degree=degree,
        controls=controls or depth_controls("fem", p["G"], averaged.gamma, p["R"]),
        contact_edge_gap=contact_edge_gap(averaged), contact_half_width=contact_half_width,
        vtu_dir=artefacts.folder() if vtu_dir == "default" else vtu_dir,
        progress=print_progress("jkr/fem") if progress == "default" else progress)
    c, counts = out["curve"], out["solver_counts"]
    result = _summarise(p, c["depth"], c["force"], c["phase"], c["contact_radius"], out["jumps"])
    size = {"dofs": out["mesh"]["n_unknowns"], "newton_iterations": int(sum(c["iterations"])),
            "evaluations": counts["evaluations"], "factorizations": counts["factorizations"],
            **step_counts(out)}
    return result, size, out


JKR = Scene(
    name="jkr",
    doc="Rigid cylinder of L-J particles indenting and retracting from a substrate (no film).",
    parameters=(
        Parameter("G", 2.0, "e/r0^2", "substrate shear modulus", minimum=0),
        Parameter("lam", 40.0, "e/r0^2", "substrate Lame lambda", minimum=0),
        Parameter("R", 200.0, "r0", "indenter radius", minimum=0),
        *adhesion_parameters(eps=0.5),
        Parameter("L", 1000, "r0", "substrate width (the lattice needs a reduced one, e.g. 200)",
                  kind=int, minimum=0),
        Parameter("H", 800, "r0", "substrate depth (the lattice needs a reduced one, e.g. 100)",
                  kind=int, minimum=0),
        Parameter("initial_gap", 6.0, "r0", "start gap between indenter and surface", minimum=0),
        Parameter("max_depth", 9.0, "r0", "deepest indenter travel from the start", minimum=0),
        *grading_parameters("rows of spacing 1 from the top"),
        Parameter("ftol", 1e-5, "e/r0", "minimiser tolerance on the largest force component",
                  minimum=0, solvers=("lattice",)),
        Parameter("min_style", "newton", "", "depth steps' minimiser: newton (Hessian of lattice "
                  "and indenter pairs on LAMMPS forces, CG where it fails) or cg (CG, then FIRE)",
                  kind=str, choices=("newton", "cg"), solvers=("lattice",)),
    ),
    result_keys=("pull_off_force", "pull_off_contact_radius", "gamma_predicted", "gamma_fit",
                 "gamma_fit_depth_weighted", "curve"),
    runners={"lattice": lambda p: run_lattice(p)[:2], "fem": lambda p: run_fem(p)[:2]},
    rules=check_parameters,
    size=problem_size,
)
