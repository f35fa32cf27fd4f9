"""Report section: the graded lattice (spacing 1 in the top rows, coarser elements of the same
energy below, hanging nodes tied) against the uniform lattice on the same domain: the wrinkle
onset on the paper's wrinkling cell for several gradings, and the JKR pull-off, from
``reports/data/graded-lattice.json`` (`fem_vs_lattice.studies.benchmarks.graded`)."""
from __future__ import annotations

import numpy as np

from fem_vs_lattice.paths.indentation import DEPTH_TOLERANCE
from fem_vs_lattice.physics.contact import contact_jumps
from fem_vs_lattice.physics.references import wrinkle_onset_strain, wrinkle_wavelength
from fem_vs_lattice.report.pulloff import case_key, jump_sequence, wave_count
from fem_vs_lattice.report.summary import paper_pulloff_reading
from fem_vs_lattice.report.tools import load_record, rel, table
from fem_vs_lattice.scenes.jkr import depth_weighted_gamma_fit

DATA = "graded-lattice"
#: the issue's accuracy targets against the uniform lattice: onset strain, JKR pull-off force,
#: wrinkle amplitude at 10 % strain
ONSET_TARGET, PULL_OFF_TARGET, AMPLITUDE_TARGET = 1e-3, 3e-3, 5e-3
#: the paper's wrinkling cell, uniform (to 10 %) and graded, and the strain their amplitudes are
#: compared at
WRINKLE_PAIR, AMPLITUDE_STRAIN = ("wrinkle-lattice-paper-uniform", "wrinkle-lattice-paper-graded"), 0.1


def _verdict(error, target):
    return f"{'within' if abs(error) <= target else 'outside'} the target ({error:+.3%}, target {target:.1%})"


#: JKR, R = 200 on 400 x 200: the uniform lattice and the graded one, each run by the scene
JKR_PAIR = ("jkr-lattice-R200-400x200", "jkr-lattice-R200-400x200-graded")
#: the issue's target for the contact half-width at pull-off: one lattice spacing
HALF_WIDTH_TARGET = 1.0


def _jkr_pair():
    """JKR on the larger block, graded against uniform: pull-off force (target
    `PULL_OFF_TARGET`), contact half-width at pull-off (target `HALF_WIDTH_TARGET` spacings) and
    the depth-weighted Eq. 4 fit of gamma, with each path's cost."""
    recs = [load_record(n) for n in JKR_PAIR]
    if not all(recs):
        return ""
    rows = []
    for name, rec in zip(JKR_PAIR, recs):
        r, p, size = rec["result"], rec["params"], rec["size"]
        rows.append((f"`{name}`", p["fine_rows"] if p["coarsest_spacing"] > 1 else "-", p["coarsest_spacing"],
                     f"{size['atoms']:,}", f"{r['pull_off_force']:.4f}", f"{r['pull_off_depth']:.4f}",
                     f"{r['pull_off_contact_radius']:.2f}", f"{depth_weighted_gamma_fit(r, p['G'], p['R']):.4f}",
                     f"{size['force_evaluations']:,}", f"{size['factorizations']:,}", f"{rec['wall_time_s']:.0f}"))
    u, g = (rec["result"] for rec in recs)
    p = recs[0]["params"]
    width = g["pull_off_contact_radius"] - u["pull_off_contact_radius"]
    return (f"\nJKR, R = {p['R']:g} on {p['L']} x {p['H']} (eps {p['eps']:g}), each lattice run by the "
            "scene (commands in the files):\n\n"
            + table(["record", "fine rows", "coarsest spacing", "atoms", "pull-off force", "pull-off depth",
                     "contact half-width at pull-off", "gamma (Eq. 4, depth-weighted)", "force evaluations",
                     "factorisations", "wall (s)"], rows)
            + f"\nPull-off, graded against uniform: "
            f"{_verdict(g['pull_off_force'] / u['pull_off_force'] - 1, PULL_OFF_TARGET)}. Contact half-width at "
            f"pull-off: {width:+.2f} spacings, {'within' if abs(width) <= HALF_WIDTH_TARGET else 'outside'} the "
            f"target of {HALF_WIDTH_TARGET:g}.\n")


#: the small pull-off cross-check scene on a body 100 deep: the uniform lattice, then graded ones,
#: at the path's default smallest depth step and at 0.002
DEEP_PULLOFF = ("pulloff-lattice-deep-uniform", "pulloff-lattice-deep-graded", "pulloff-lattice-deep-graded-fine40",
                "pulloff-lattice-deep-graded-fine84", "pulloff-lattice-deep-uniform-step0.002",
                "pulloff-lattice-deep-graded-step0.002")


def _deep_pulloff():
    """The pull-off cross-check scene 100 deep, graded lattices against the uniform one at the
    same smallest depth step."""
    recs = [(n, load_record(n)) for n in DEEP_PULLOFF]
    recs = [(n, r) for n, r in recs if r]
    uniform = {r["params"]["min_step"]: r for _, r in recs if r["params"]["coarsest_spacing"] == 1}
    if not uniform or len(recs) == len(uniform):
        return ""
    rows, worst, flat = [], 0.0, []
    for name, rec in recs:
        p, r, size = rec["params"], rec["result"], rec["size"]
        ref = uniform.get(p["min_step"])
        graded = p["coarsest_spacing"] > 1
        errors = [r[k] / ref["result"][k] - 1.0 if graded and ref else None
                  for k in ("pull_off_force", "flat_pull_off_force", "normalized_pull_off")]
        if graded and ref:
            worst = max(worst, errors[0], key=abs)
            flat.append((p["fine_rows"], errors[1]))
        evaluations = sum(size[k]["force_evaluations"] for k in ("wrinkled", "flat") if k in size)
        rows.append((f"`{name}`", p["fine_rows"] if graded else "-", p["coarsest_spacing"], f"{p['min_step']:g}",
                     f"{size['atoms']:,}", f"{r['pull_off_force']:.4f}", f"{r['flat_pull_off_force']:.4f}",
                     f"{r['normalized_pull_off']:.4f}", f"{r['flat']['pull_off_depth']:.4f}",
                     *("-" if e is None else f"{e:+.3%}" for e in errors),
                     f"{evaluations:,}", f"{rec['wall_time_s']:.0f}"))
    p = recs[0][1]["params"]
    return (f"\nPull-off on the small cross-check scene 100 deep instead of 20 ({p['L']} x {p['H']}, "
            f"h = {p['h']}, R = {p['R']:g}, eps {p['eps']:g}, strain {p['strain']:g}, travel "
            f"{p['max_depth']:g}), each graded lattice against the uniform one at the same smallest "
            "depth step (`min_step`); commands in the files:\n\n"
            + table(["record", "fine rows", "coarsest spacing", "min_step", "atoms", "pull-off", "flat pull-off",
                     "normalized", "flat pull-off depth", "pull-off vs uniform", "flat vs uniform",
                     "normalized vs uniform", "force evaluations", "wall (s)"], rows)
            + f"\nWrinkled pull-off, graded against uniform, worst case: {_verdict(worst, PULL_OFF_TARGET)}. "
            f"The flat pull-off differs by {min(e for _, e in flat):+.3%} to {max(e for _, e in flat):+.3%} "
            f"over fine bands of {min(f for f, _ in flat)} to {max(f for f, _ in flat)} rows.\n")


#: pull-off on the graded stand-in for the paper's cell (L = 2032): the FEM seeded with Eq. 3's 25
#: waves and with the lattice's 24 (at the scene's strain and at 0.05), and the lattice at the
#: scene's strain and eps and at the others of the paper's strain and eps curves; both at eps 0.5
#: under the published protocol (the published input's case)
PAPER_CELL_PULLOFF = ("pulloff-fem-paper-L2032", "pulloff-fem-paper-L2032-24waves",
                      "pulloff-fem-paper-L2032-24waves-strain0.05", "pulloff-fem-paper-L2032-24waves-eps0.25",
                      "pulloff-fem-paper-L2032-24waves-eps1.0", "pulloff-lattice-paper-L2032",
                      "pulloff-lattice-paper-L2032-strain0", "pulloff-lattice-paper-L2032-strain0.05",
                      "pulloff-lattice-paper-L2032-eps0.25", "pulloff-lattice-paper-L2032-eps1.0",
                      "pulloff-lattice-paper-L2032-eps1.0-strain0", "pulloff-fem-paper-L2032-24waves-published",
                      "pulloff-lattice-paper-L2032-published")


def _wrinkle_amplitude():
    """The wrinkle amplitude of the paper's wrinkling cell, graded against uniform, at the uniform
    path's last strain up to `AMPLITUDE_STRAIN` (the graded curve interpolated there: the two
    lattices' strain grids start from their own onsets)."""
    uniform, graded = (load_record(n) for n in WRINKLE_PAIR)
    if not (uniform and graded):
        return ""
    cu, cg = uniform["result"]["amplitude_curve"], graded["result"]["amplitude_curve"]
    su = [s for s in cu["strain"] if s <= AMPLITUDE_STRAIN + 1e-9]
    strain = su[-1]
    a_u = cu["amplitude"][len(su) - 1]
    a_g = float(np.interp(strain, cg["strain"], cg["amplitude"]))
    p = uniform["params"]
    return (f"\nWrinkle amplitude on {p['L']} x {p['lattice_H']} at strain {strain:.4f}: uniform "
            f"{a_u:.4f} (`{WRINKLE_PAIR[0]}`, {uniform['size']['atoms']:,} atoms, {uniform['wall_time_s']:.0f} s), "
            f"graded {a_g:.4f} (`{WRINKLE_PAIR[1]}`, {graded['size']['atoms']:,} atoms, interpolated to that "
            f"strain): {_verdict(a_g / a_u - 1, AMPLITUDE_TARGET)}.\n")


#: the FEM's default-protocol sweeps on the paper's cell (L = 2022, Eq. 3's 25 waves): a lattice
#: run on the L = 2032 cell that no FEM record of `PAPER_CELL_PULLOFF` matches is compared with these
PAPER_FEM_SWEEPS = ("pulloff-strain-sweep-fem", "pulloff-eps-sweep-fem")
#: the issue's target for the normalized pull-off, lattice against FEM
NORMALIZED_TARGET = 0.1


#: what a lattice pull-off record and its FEM counterpart share (`_fem_counterpart`), besides the protocol
COUNTERPART_KEYS = ("h", "R", "eps", "strain", "max_depth")


def _fem_counterpart(lat, fems):
    """The FEM record for the lattice record ``lat`` among ``fems``: the same film, radius, eps,
    strain, depth and protocol; on the lattice's cell with its wave count if the FEM ran one,
    else on the nearest cell; None if the FEM has no such run."""
    case = case_key(lat["params"], COUNTERPART_KEYS)
    same = [f for f in fems if case_key(f["params"], COUNTERPART_KEYS) == case]
    if not same:
        return None
    L, waves = lat["params"]["L"], wave_count(lat)
    return min(same, key=lambda f: (abs(f["params"]["L"] - L), wave_count(f) != waves))


def _flat_counterpart(lat, fems):
    """The FEM record whose flat reference is that of the lattice's flat run ``lat``: the same
    film, radius, eps, depth and protocol, any strain (every pull-off record holds its flat path),
    on the nearest cell; None if there is none."""
    keys = tuple(k for k in COUNTERPART_KEYS if k != "strain")
    same = [f for f in fems if case_key(f["params"], keys) == case_key(lat["params"], keys)]
    return min(same, key=lambda f: abs(f["params"]["L"] - lat["params"]["L"])) if same else None


def _paper_cell_against_fem(lattice_records, fem_records):
    """Each wrinkled lattice run on the paper's cell against its FEM counterpart
    (`_fem_counterpart`): pull-off, flat and normalized pull-off, the paper's reading, and the two
    contact-jump sequences; before them each flat lattice run (strain 0) against the FEM's flat
    path of its eps (`_flat_counterpart`)."""
    rows, jumps, flats = [], [], []
    for name, lat in lattice_records:
        p = lat["params"]
        if not p["strain"]:
            fem = _flat_counterpart(lat, fem_records)
            if fem is not None:
                a, b = lat["result"]["flat_pull_off_force"], fem["result"]["flat_pull_off_force"]
                flats.append((f"`{name}`", f"{p['eps']:g}", f"{a:.3f}", f"{b:.3f}",
                              f"{fem['params']['L']} x {fem['params']['H']}", rel(a, b)))
            continue
        fem = _fem_counterpart(lat, fem_records)
        if fem is None:
            continue
        a, b = lat["result"], fem["result"]
        diff = a["normalized_pull_off"] / b["normalized_pull_off"] - 1.0
        key, value = ("eps", p["eps"]) if p["eps"] != 0.1 else ("strain", p["strain"])
        reading = paper_pulloff_reading(key, value, a["normalized_pull_off"]) or "-"
        rows.append((f"`{name}`", f"{p['eps']:g}", f"{p['strain']:g}", wave_count(lat),
                     f"{fem['params']['L']} x {fem['params']['H']}, {wave_count(fem)} waves",
                     f"{a['pull_off_force']:.3f}", f"{b['pull_off_force']:.3f}", rel(a["pull_off_force"], b["pull_off_force"]),
                     f"{a['flat_pull_off_force']:.3f}", f"{b['flat_pull_off_force']:.3f}",
                     rel(a["flat_pull_off_force"], b["flat_pull_off_force"]),
                     f"{a['normalized_pull_off']:.4f}", f"{b['normalized_pull_off']:.4f}",
                     _verdict(diff, NORMALIZED_TARGET), reading))
        jumps.append(f"- `{name}`: lattice {jump_sequence(a)}; FEM {jump_sequence(b)}\n")
    flat = ("\nThe lattice's flat reference runs (strain 0) against the FEM's flat path of the same eps "
            "(every FEM pull-off record holds one), on the nearest cell:\n\n"
            + table(["lattice record", "eps", "flat pull-off lattice", "FEM", "FEM cell", "lattice vs FEM"], flats)
            if flats else "")
    if not rows:
        return flat
    return (flat + "\nThe lattice against the FEM on the paper's cell, each lattice run with the FEM's run of the "
            "same eps, strain and protocol, on the lattice's cell (2032) with its wave count where the FEM "
            "ran it, else on the paper's (2022, Eq. 3's 25 waves); the paper's reading is that of its "
            "h = 4 design curves (Sec. 5.2-5.3):\n\n"
            + table(["lattice record", "eps", "strain", "lattice waves", "FEM cell", "pull-off lattice", "FEM",
                     "lattice vs FEM", "flat lattice", "FEM", "lattice vs FEM", "normalized lattice", "FEM",
                     "normalized: lattice vs FEM", "paper's reading (lattice)"], rows)
            + "\nContact jumps (number of wrinkles in contact before->after, at the depth), lattice and FEM:\n\n"
            + "".join(jumps))


def _paper_cell_pulloff(lattice_waves, eq3_waves):
    """The pull-off scene on the L = 2032 cell: each committed record's normalized pull-off with
    the wave count it ran on (the FEM's seed; the lattice's critical mode, ``lattice_waves``;
    ``eq3_waves``: Eq. 3's whole number of waves in the cell), its wall time and, where the
    record has it, its CPU time (a cost that grows less than the wall time with other runs on the machine)."""
    recs = [(n, load_record(n)) for n in PAPER_CELL_PULLOFF]
    recs = [(n, r) for n, r in recs if r]
    if not recs:
        return ""
    rows = []
    for name, rec in recs:
        r, size = rec["result"], rec["size"]
        fem = rec["solver"] == "fem"
        waves = size["wrinkled"]["n_waves"] if fem else lattice_waves
        rows.append((f"`{name}`", rec["solver"], f"{rec['params']['eps']:g}", f"{rec['params']['strain']:g}",
                     waves if rec["params"]["strain"] else "-",
                     f"{size['dofs']:,} unknowns" if fem else f"{size['atoms']:,} atoms",
                     f"{DEPTH_TOLERANCE['fem'] if fem else rec['params']['min_step']:g}",
                     f"{r['pull_off_force']:.4f}", f"{r['flat_pull_off_force']:.4f}", f"{r['normalized_pull_off']:.4f}",
                     len(contact_jumps(r)), f"{rec['wall_time_s']:.0f}",
                     f"{rec['cpu_time_s']:.0f}" if "cpu_time_s" in rec else "-"))
    p = recs[0][1]["params"]
    fems = [r for _, r in recs if r["solver"] == "fem"]
    fems += [q for sweep in map(load_record, PAPER_FEM_SWEEPS) if sweep for q in sweep["points"]]
    return (f"\nThe pull-off scene (R = {p['R']:g}) on this "
            f"cell; commands in the files. Eq. 3's wave count ({eq3_waves}) and the lattice's "
            f"({lattice_waves}) differ, so the FEM runs both:\n\n"
            + table(["record", "solver", "eps", "strain", "waves", "size", "smallest depth step", "pull-off",
                     "flat pull-off", "normalized", "contact jumps", "wall (s)", "CPU (s)"], rows)
            + _paper_cell_against_fem([(n, r) for n, r in recs if r["solver"] == "lattice"], fems))


#: the lattice pull-off path's smallest depth step (``min_step``) on the two reduced cross-check
#: scenes, the scene's default 0.01 first, and the tolerance its pull-off's snap is located to
#: (``pulloff_step``; a record without it located every snap to ``min_step``): what a path at 0.1,
#: the published input's depth increment, costs in accuracy, where the paper's cell runs at it
MIN_STEP_STUDY = {"small cross-check": ("pulloff-lattice-step-small-0.01", "pulloff-lattice-step-small-0.02",
                                        "pulloff-lattice-step-small-0.05", "pulloff-lattice-step-small-0.1",
                                        "pulloff-lattice-step-small-0.05-pulloff0.01",
                                        "pulloff-lattice-step-small-0.1-pulloff0.01"),
                  "cross-check 337 x 30": ("pulloff-lattice-step-337x30-0.01", "pulloff-lattice-step-337x30-0.1",
                                           "pulloff-lattice-step-337x30-0.1-pulloff0.01")}


def _min_step_study():
    """Each reduced cross-check scene's lattice pull-off at each smallest depth step and pull-off
    tolerance, against the first record (min_step 0.01): pull-off, flat pull-off and normalized
    pull-off, with the paths' counts."""
    rows = []
    for scene, names in MIN_STEP_STUDY.items():
        recs = [(n, load_record(n)) for n in names]
        recs = [(n, rec) for n, rec in recs if rec]
        finest = recs[0][1] if recs and recs[0][0] == names[0] else None
        for name, rec in recs:
            p, r, size = rec["params"], rec["result"], rec["size"]
            paths = [size[k] for k in ("wrinkled", "flat")]
            errors = ["-" if finest is None or rec is finest else f"{r[k] / finest['result'][k] - 1:+.2%}"
                      for k in ("pull_off_force", "flat_pull_off_force", "normalized_pull_off")]
            rows.append((scene, f"`{name}`", f"{p['min_step']:g}", f"{min(p['min_step'], p.get('pulloff_step', 1.0)):g}",
                         f"{size['atoms']:,}", f"{r['pull_off_force']:.4f}", f"{r['flat_pull_off_force']:.4f}",
                         f"{r['normalized_pull_off']:.4f}", *errors, len(contact_jumps(r)),
                         f"{sum(q['force_evaluations'] for q in paths):,}",
                         f"{sum(q['factorizations'] for q in paths):,}",
                         f"{sum(q['wall_time_s'] for q in paths):.0f}"))
    if not rows:
        return ""
    return ("\nThe lattice pull-off's smallest depth step (`min_step`, to which each snap is located) on the "
            "reduced cross-check scenes, and the step to which a snap that may set the pull-off is located "
            "(`pulloff_step`: a snap that ends the most tensile stretch of the retraction so far), each "
            "against min_step 0.01 (the scene's default); the paper's cell runs at min_step 0.1, the "
            "published input's depth increment, with pulloff_step 0.01 (commands in the files; the paths' "
            "own wall times, the compressed cells from the cache):\n\n"
            + table(["scene", "record", "min_step", "pull-off located to", "atoms", "pull-off", "flat pull-off",
                     "normalized", "pull-off vs 0.01", "flat vs 0.01", "normalized vs 0.01", "contact jumps",
                     "force evaluations", "factorisations", "paths' wall (s)"], rows))


def section(quick, where):
    data = load_record(DATA)
    if not data:
        return ""
    text = ("## Graded lattice against the uniform lattice\n\n"
            "The graded lattice keeps the paper's spacing-1 lattice in the top `fine_rows` rows and "
            "doubles the spacing below, `transition_rows` rows of each spacing, to "
            "`coarsest_spacing`; the nodes of a fine-coarse interface without a coarse partner are "
            "tied to the interpolation of their neighbours (eliminated in the Newton driver). "
            f"Data `reports/data/{DATA}.json`, command `{data['command']}`.\n")
    onset = data.get("onset", {})
    uniform = onset.get("uniform")
    if uniform and onset.get("graded"):
        rows = [("uniform", "-", "-", "-", f"{uniform['atoms']:,}", f"{uniform['critical_strain']:.6f}", "-",
                 f"{uniform['wall_time_s']:.0f}")]
        rows += [("graded", c["fine_rows"], c["transition_rows"], c["coarsest_spacing"], f"{c['atoms']:,}",
                  f"{c['critical_strain']:.6f}", _verdict(c["relative_error"], ONSET_TARGET),
                  f"{c['wall_time_s']:.0f}") for c in onset["graded"]]
        b = onset["bilayer"]
        text += (f"\nWrinkle onset (critical strain of the linear bifurcation) on {onset['L']} x "
                 f"{onset['H']}, film h = {b['h']}, Gf/Gs = {b['Gf'] / b['Gs']:g}:\n\n"
                 + table(["lattice", "fine rows", "transition rows", "coarsest spacing", "atoms",
                          "onset strain", "against the uniform", "wall (s)"], rows))
    jkr = data.get("jkr")
    if jkr:
        u, g, p = jkr["uniform"], jkr["graded"], jkr["params"]
        stopped = f" It stopped: {g['failure']}" if g.get("failure") else ""
        text += (f"\nJKR, R = {p['R']:g} on {p['L']} x {p['H']} (eps {p['eps']:g}): the uniform lattice "
                 f"(`{u['source']}`, {u['atoms']:,} atoms, {u['wall_time_s']:.0f} s) against the graded "
                 f"({g['fine_rows']} fine rows, coarsest spacing {g['coarsest_spacing']}, {g['atoms']:,} atoms, "
                 f"{g['wall_time_s']:.0f} s).{stopped}\n\n"
                 + table(["lattice", "pull-off force", "pull-off depth"],
                         [("uniform", f"{u['pull_off_force']:.4f}", f"{u['pull_off_depth']:.3f}"),
                          ("graded", f"{g['pull_off_force']:.4f}", f"{g['pull_off_depth']:.3f}")])
                 + f"\nPull-off, graded against uniform: {_verdict(jkr['relative_error'], PULL_OFF_TARGET)}.\n")
    cell = data.get("onset_pulloff")
    if cell:
        b = cell["bilayer"]
        rows = [(c["fine_rows"], c["coarsest_spacing"], f"{c['atoms']:,}", f"{c['critical_strain']:.6f}",
                 c["n_waves"], f"{c['change_from_finest']:+.3%}", f"{c['wall_time_s']:.0f}")
                for c in cell["graded"]]
        text += (f"\nWrinkle onset of the pull-off scene's bilayer (h = {b['h']}) on {cell['L']} x {cell['H']}, "
                 "the paper's cell made divisible by the coarsest spacing (2022 = 2 x 1011). The uniform "
                 "lattice (2 million atoms) does not fit this machine; the fine band is chosen by the "
                 "change of the onset as it doubles"
                 + ("" if cell.get("complete", True) else
                    f" (not all bands have finished: the deepest here has {cell['graded'][-1]['fine_rows']} fine rows)")
                 + ":\n\n"
                 + table(["fine rows", "coarsest spacing", "atoms", "onset strain", "waves",
                          "against the deepest band", "wall (s)"], rows))
        wavelength, onset = wrinkle_wavelength(b["h"], b["Gs"], b["Gf"]), wrinkle_onset_strain(b["Gs"], b["Gf"])
        finest = cell["graded"][-1]
        text += (f"\nEq. 3 gives onset {onset:.5f} and wavelength "
                 f"{wavelength:.2f}, {cell['L'] / wavelength:.2f} waves in {cell['L']} (the FEM's pull-off "
                 f"cell is seeded with the nearest whole number, {round(cell['L'] / wavelength)}); the "
                 f"lattice's critical mode has {finest['n_waves']} (wavelength {cell['L'] / finest['n_waves']:.2f}), "
                 f"onset {finest['critical_strain'] / onset - 1:+.1%} "
                 "from Eq. 3.\n")
        text += _paper_cell_pulloff(finest["n_waves"], round(cell["L"] / wavelength))
    text += _jkr_pair() + _wrinkle_amplitude() + _deep_pulloff() + _min_step_study()
    return text + ("\nWall times were measured with other runs sharing the two cores; the uniform "
                   "JKR record is older than the graded run (see its provenance).\n")
