"""Scene `wrinkle`: wrinkling onset and evolution of a compressed film-substrate bilayer (paper
Sec. 3, Fig. 2), both solvers.

Onset: where the flat compressed state loses stability (the Hessian's lowest eigenvalue crosses
zero), each solver on its own discretisation. Evolution: continuation in strain from a small
imperfection in the critical mode; amplitude, wave count, period doubling and the onset read from
the amplitude growth are measured here, by `surface.py`, identically for both.
"""
from __future__ import annotations

import sys

import numpy as np

from fem_vs_lattice import artefacts
from fem_vs_lattice.scenes.parameters import (bilayer_atoms, bilayer_parameters, grading_parameters, grading_record,
                                               lattice_grading)
from fem_vs_lattice.scenes.base import NoResult, Parameter, Scene, SceneError
from fem_vs_lattice.physics.surface import (PERIOD_DOUBLING_RATIO, dominant_wave_count, onset_from_amplitude,
                      period_doubling_ratio, surface_amplitude)


#: the most strain increments a path may take (strain_max / strain_step): a finer step than that
#: resolves nothing the onset's fine steps (0.001) do not, and would not finish
MAX_PATH_STEPS = 2000
#: before any work strain_max must exceed this fraction of Eq. 3's onset: the computed onsets of
#: both solvers lie within a few per cent of Eq. 3, so below it no path can wrinkle; above it the
#: computed onset decides (`check_onset`)
ONSET_MARGIN = 0.5


def check_parameters(solver, p):
    """Rules between parameters (`Scene.rules`): the film thinner than the body; a compressive
    strain_max below 0.5 and above `ONSET_MARGIN` of the classical onset (Eq. 3); strain_step below strain_max, and at most `MAX_PATH_STEPS`
    of them; a graded lattice relaxed by Newton (`lattice.wrinkle.check_minimiser`) and laid
    out within L x lattice_H (`lattice.builders.graded_layout`), checked here so that a bad
    layout is refused before the onset's work."""
    from fem_vs_lattice.physics.references import wrinkle_onset_strain

    H = p["lattice_H"] if solver == "lattice" else p["H"]
    name = "lattice_H" if solver == "lattice" else "H"
    if p["h"] >= H:
        raise SceneError(f"film thickness h = {p['h']} must be smaller than the body height "
                         f"{name} = {H}")
    if not p["strain_max"] < 0.5:
        raise SceneError(f"strain_max must be a compressive strain below 0.5, got {p['strain_max']}")
    onset = wrinkle_onset_strain(p["Gs"], p["Gf"])
    if not p["strain_max"] > ONSET_MARGIN * onset:
        raise SceneError(f"strain_max = {p['strain_max']} is far below the wrinkling onset (Eq. 3: "
                         f"{onset:.4g} for Gf/Gs = {p['Gf'] / p['Gs']:g}): the film would not "
                         f"wrinkle; need strain_max > {onset:.4g} or so")
    if not p["strain_step"] < p["strain_max"]:
        raise SceneError(f"strain_step = {p['strain_step']} must be smaller than strain_max = "
                         f"{p['strain_max']}")
    if p["strain_max"] / p["strain_step"] > MAX_PATH_STEPS:
        raise SceneError(f"strain_step = {p['strain_step']} would take more than {MAX_PATH_STEPS} "
                         f"steps to strain_max = {p['strain_max']}: need strain_step >= "
                         f"{p['strain_max'] / MAX_PATH_STEPS:.3g}")
    grading = lattice_grading(p) if solver == "lattice" else None
    if grading is not None:
        from lattice.builders import graded_layout
        from lattice.wrinkle import check_minimiser

        check_minimiser(p["min_style"], grading)
        graded_layout(p["L"], p["lattice_H"], [p["lattice_H"] - p["h"], p["h"]], grading,
                      periodic_x=True)


def problem_size(solver, p):
    """Atoms of the lattice's periodic bilayer, uniform or graded (`parameters.bilayer_atoms`); {}
    for the FEM."""
    return {"atoms": bilayer_atoms(p, p["lattice_H"])} if solver == "lattice" else {}


def check_onset(critical_strain, strain_max):
    """The computed onset must lie on the path (else `NoResult`): the check's description."""
    if not critical_strain < strain_max:
        raise NoResult(f"the computed wrinkling onset {critical_strain:.4g} is not below "
                       f"strain_max = {strain_max}: the path would not wrinkle; raise strain_max")
    return f"onset {critical_strain:.4g} below strain_max {strain_max}"


def path_strains(critical_strain, strain_max, strain_step, fine_step=0.001):
    """Strain increments: fine around onset (so the amplitude fit has points), coarse after."""
    start = max(0.5 * critical_strain, critical_strain - 5 * fine_step)
    fine = np.arange(start, critical_strain + 12 * fine_step, fine_step)
    coarse = np.arange(fine[-1] + strain_step, strain_max + 1e-12, strain_step)
    return [float(e) for e in np.concatenate([[0.5 * start], fine, coarse]) if e <= strain_max]


#: strains whose surface profiles the run record keeps (the nearest path strain to each)
SNAPSHOT_STRAINS = (0.05, 0.1, 0.15, 0.2, 0.25)


def _snapshots(strains, profiles):
    """Surface profiles (reference x, current x, current y; 4 decimals) at the path strains
    nearest to SNAPSHOT_STRAINS within the path's range, and at its last strain."""
    strains = np.asarray(strains)
    picks = sorted({int(np.argmin(np.abs(strains - e))) for e in SNAPSHOT_STRAINS
                    if e <= strains[-1] + 0.5 * (strains[-1] - strains[-2])} | {len(strains) - 1})
    r = lambda a: np.round(np.asarray(a, float), 4).tolist()
    return {"strain": [float(strains[i]) for i in picks],
            "x_reference": r(profiles[0][0]),
            "x": [r(profiles[i][1]) for i in picks],
            "y": [r(profiles[i][2]) for i in picks]}


def _evolution(strains, profiles, L, seed_amplitude, n_waves):
    """Amplitude curve, onset from amplitude, period doubling and snapshots from surface profiles
    (reference x, current x, current y) at each strain."""
    amplitude = [surface_amplitude(y) for _, _, y in profiles]
    ratios = [period_doubling_ratio(x, y, L, n_waves) for x, _, y in profiles]
    # only a grown pattern can double its period: before onset the seed's own components rule
    doubled = [e for e, r, a in zip(strains, ratios, amplitude)
               if r >= PERIOD_DOUBLING_RATIO and a > 10.0 * seed_amplitude]
    try:
        onset, used = onset_from_amplitude(strains, amplitude, seed_amplitude)
    except ValueError as exc:
        raise NoResult(f"no onset could be read from the amplitude growth: {exc}") from None
    return {
        "amplitude_curve": {"strain": list(strains), "amplitude": amplitude,
                            "period_doubling_ratio": ratios},
        "critical_strain_from_amplitude": onset,
        "amplitude_fit_points": used,
        "period_doubling_strain": doubled[0] if doubled else None,
        "wave_count_at_end": dominant_wave_count(profiles[-1][0], profiles[-1][2], L),
        "surface_profiles": _snapshots(strains, profiles),
        "checks": [f"the amplitude grew past ten times the seed; onset fitted on {used} points"],
    }


def _headline_strains(strains, critical_strain):
    """The states worth opening in ParaView / OVITO (`run --artefacts`): the first strain past
    onset and the last one."""
    past = [e for e in strains if e >= critical_strain]
    return sorted({past[0], strains[-1]}) if past else [strains[-1]]


def _run_lattice(p):
    from lattice.wrinkle import BilayerCompression, PathPredictor, seed_imperfection

    L, H = p["L"], p["lattice_H"]
    grading = lattice_grading(p)
    with BilayerCompression(p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"], L, H,
                            force_tolerance=p["ftol"], min_style=p["min_style"],
                            grading=grading) as cell:
        e_c, mode = cell.critical_strain()
        onset_check = check_onset(e_c, p["strain_max"])
        top_x = cell.lattice.positions[cell.top, 0]
        n_waves = dominant_wave_count(top_x, mode[cell.top, 1], L)
        cell.reset()
        seed = p["seed_amplitude"]
        # the imperfection's shape, largest y displacement 1
        direction = seed_imperfection(cell.lattice.positions, mode, 1.0, L, n_waves,
                                      p["lattice_subharmonic"], symmetric=True,
                                      spacing=p["coarsest_spacing"])
        predictor = PathPredictor(cell, e_c)
        strains = path_strains(e_c, p["strain_max"], p["strain_step"])
        headline = _headline_strains(strains, e_c)
        profiles = []
        for e in strains:
            if e >= e_c and not predictor.wrinkled:
                start = cell.wrinkled_start(e, direction, seed)
            else:
                start = predictor.predict(e)
            cell.compress_to(e, start)
            predictor.record(e, cell.positions())
            if e in headline:
                dump = artefacts.path(f"wrinkle-lattice-strain{e:.4f}.dump")
                if dump:  # every rank calls it (collective); a LAMMPS text dump for OVITO
                    cell.session.write_dump(dump)
            x_ref, x, y = cell.surface()
            profiles.append((x_ref, x, y))
            print(f"wrinkle/lattice: strain {e:.4f} amplitude {surface_amplitude(y):.4f} "
                  f"force evaluations {cell.force_evaluations}", file=sys.stderr, flush=True)
        path_evaluations = cell.force_evaluations
        onset_evaluations = cell.onset_force_evaluations
        newton = dict(cell.newton_stats, fire_fallbacks=cell.fire_fallbacks) if cell.newton else None
        atoms = cell.atoms
        substep_rescues = cell.substep_rescues
    result = {
        "critical_strain": e_c,
        "n_waves": n_waves,
        "wavelength_reference": L / n_waves,
        "wavelength": L * (1 - e_c) / n_waves,
        **_evolution(strains, profiles, L, seed, n_waves),
    }
    result["checks"].insert(0, onset_check)
    size = {"atoms": atoms, "lattice_H": H,
            "grading": grading_record(grading, H),
            "force_evaluations_onset": onset_evaluations,
            "force_evaluations_path": path_evaluations, "newton": newton,
            "substep_rescues": substep_rescues,
            "force_evaluations_published_protocol_estimate": int(round(p["strain_max"] / 0.001)) * 30000}
    return result, size


def _run_fem(p):
    from fem.wrinkle import compress_bilayer, neutral_stability_curve

    from fem_vs_lattice.physics.references import wrinkle_wavelength

    bilayer = (p["Gs"], p["lam_s"], p["Gf"], p["lam_f"], p["h"])
    # the scan range only: Eq. 3's wavelength brackets the minimum, it does not set it
    guess = wrinkle_wavelength(p["h"], p["Gs"], p["Gf"])
    onset = neutral_stability_curve(*bilayer, p["H"], np.linspace(0.6, 1.6, 9) * guess)
    onset_check = check_onset(onset["critical_strain"], p["strain_max"])
    L = p["L"]
    n_waves = max(1, int(round(L / onset["wavelength_reference"])))
    strains = path_strains(onset["critical_strain"], p["strain_max"], p["strain_step"])
    path = compress_bilayer(*bilayer, L, p["H"], strains, n_waves=n_waves,
                            seed_amplitude=p["seed_amplitude"],
                            subharmonic_fraction=p["subharmonic_fraction"], vtu_dir=artefacts.folder(),
                            vtu_strains=_headline_strains(strains, onset["critical_strain"]),
                            progress=lambda e, rec: print(f"wrinkle/fem: strain {e:.4f} "
                                                         f"({rec['solver'].n_unknowns:,} unknowns)",
                                                         file=sys.stderr, flush=True))
    profiles = [(np.asarray(path["x_reference"]), np.asarray(x), np.asarray(y))
                for x, y in zip(path["surface_x"], path["surface_y"])]
    result = {
        "critical_strain": onset["critical_strain"],
        "wavelength_reference": onset["wavelength_reference"],
        "wavelength": onset["wavelength"],
        "n_waves": n_waves,
        "neutral_stability_curve": onset["curve"],
        "critical_strain_n_waves_cell": path["critical_strain_n_waves"],
        **_evolution(path["strain"], profiles, L, p["seed_amplitude"], n_waves),
    }
    result["checks"].insert(0, onset_check)
    size = {"dofs_onset_cell": onset["dofs"], "dofs": path["dofs"],
            "newton_iterations": int(np.sum(path["newton_iterations"])),
            "onset_wall_time_s": onset["wall_time_s"]}
    return result, size


WRINKLE = Scene(
    name="wrinkle",
    doc="Periodic bilayer compressed in x: wrinkling onset, wavelength, amplitude growth, period doubling.",
    parameters=(
        *bilayer_parameters(h=2),
        Parameter("L", 337, "r0", "periodic cell length", kind=int, minimum=0),
        Parameter("H", 300, "r0", "body height (FEM)", kind=int, minimum=0, solvers=("fem",)),
        Parameter("lattice_H", 60, "r0", "body height of the lattice (reduced depth; the FEM "
                  "shows the onset does not depend on it)", kind=int, minimum=0,
                  solvers=("lattice",)),
        Parameter("strain_max", 0.25, "", "largest compressive strain", minimum=0),
        Parameter("strain_step", 0.005, "", "strain increment away from onset", minimum=0),
        Parameter("seed_amplitude", 0.01, "r0", "imperfection amplitude in the critical mode",
                  minimum=0),
        # the period-2L/n part of the imperfection, in each solver's own form (a surface Fourier
        # component c_{n/2} / c_n of f / 2 in the FEM, f in the lattice): the defaults are the
        # committed runs'
        Parameter("subharmonic_fraction", 0.05, "", "FEM imperfection: the critical mode times "
                  "(1 + f cos(pi n x / L + 1)), a geometric (stress-free) imperfection; its period-2L/n "
                  "surface component is f / 2 of the wrinkle's", minimum=0, solvers=("fem",)),
        Parameter("lattice_subharmonic", 0.01, "", "lattice seed: the critical mode plus f of its "
                  "amplitude in cos(pi n (x - x_c) / L) decaying with depth, a displacement of the "
                  "first state past onset (the reference lattice stays perfect)", minimum=0,
                  solvers=("lattice",)),
        # the graded lattice: spacing 1 in the film and the substrate's top fine_rows rows,
        # coarser below; fine_rows = 20, the fewest whose onset is within 0.1 % of the uniform
        # lattice's in the convergence study `studies.benchmarks.graded`
        # (reports/data/graded-lattice.json)
        *grading_parameters("rows of spacing 1 from the top (film included)"),
        Parameter("ftol", 1e-6, "e/r0", "minimiser tolerance on the largest force component",
                  minimum=0, solvers=("lattice",)),
        Parameter("min_style", "newton", "", "minimiser: newton (lattice Hessian on LAMMPS forces, "
                  "CG where it fails) or a LAMMPS min_style", kind=str,
                  choices=("newton", "cg", "hftn", "fire"), solvers=("lattice",)),
    ),
    result_keys=("critical_strain", "wavelength", "wavelength_reference", "n_waves",
                 "amplitude_curve", "period_doubling_strain"),
    runners={"lattice": _run_lattice, "fem": _run_fem},
    rules=check_parameters,
    size=problem_size,
)
