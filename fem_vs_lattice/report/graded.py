"""Report section: the graded lattice (spacing 1 in the top rows, coarser elements of the same
energy below, hanging nodes tied) against the uniform lattice on the same domain: the wrinkle
onset on the paper's wrinkling cell for several gradings, and the JKR pull-off, from
``reports/data/graded-lattice.json`` (`fem_vs_lattice.studies.benchmarks.graded`)."""
from __future__ import annotations

from fem_vs_lattice.report.tools import load_record, table

DATA = "graded-lattice"
#: the issue's accuracy targets against the uniform lattice: onset strain, JKR pull-off force
ONSET_TARGET, PULL_OFF_TARGET = 1e-3, 3e-3


def _verdict(error, target):
    return f"{'within' if abs(error) <= target else 'outside'} the target ({error:+.3%}, target {target:.1%})"


#: the small pull-off cross-check scene on a body 100 deep, uniform and graded lattice
DEEP_PULLOFF = ("pulloff-lattice-deep-uniform", "pulloff-lattice-deep-graded")


def _deep_pulloff():
    """The pull-off cross-check scene 100 deep, the graded lattice against the uniform."""
    recs = [load_record(n) for n in DEEP_PULLOFF]
    if not all(recs):
        return ""
    u, g = recs
    p = g["params"]
    rows = []
    for name, rec in (("uniform", u), ("graded", g)):
        r, size = rec["result"], rec["size"]
        evaluations = sum(size[k]["force_evaluations"] for k in ("wrinkled", "flat") if k in size)
        rows.append((name, f"{size['atoms']:,}", f"{r['pull_off_force']:.4f}", f"{r['flat_pull_off_force']:.4f}",
                     f"{r['normalized_pull_off']:.4f}", f"{evaluations:,}", f"{rec['wall_time_s']:.0f}"))
    errors = {k: g["result"][k] / u["result"][k] - 1.0
              for k in ("pull_off_force", "flat_pull_off_force", "normalized_pull_off")}
    return (f"\nPull-off on the small cross-check scene 100 deep ({p['L']} x {p['H']}, h = {p['h']}, "
            f"R = {p['R']:g}, eps {p['eps']:g}, strain {p['strain']:g}, travel {p['max_depth']:g}; graded "
            f"{p['fine_rows']} fine rows, coarsest spacing {p['coarsest_spacing']}): "
            + ", ".join(f"`{n}`" for n in DEEP_PULLOFF) + ", commands in the files.\n\n"
            + table(["lattice", "atoms", "pull-off force", "flat pull-off", "normalized",
                     "force evaluations", "wall (s)"], rows)
            + "\nGraded against uniform: pull-off " + _verdict(errors["pull_off_force"], PULL_OFF_TARGET)
            + f"; flat pull-off {errors['flat_pull_off_force']:+.3%}; normalized "
            f"{errors['normalized_pull_off']:+.3%}.\n")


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
                 f"{c['change_from_finest']:+.3%}", f"{c['wall_time_s']:.0f}") for c in cell["graded"]]
        text += (f"\nWrinkle onset of the pull-off scene's bilayer (h = {b['h']}) on {cell['L']} x {cell['H']}, "
                 "the paper's cell made divisible by the coarsest spacing (2022 = 2 x 1011). The uniform "
                 "lattice (2 million atoms) does not fit this machine; the fine band is chosen by the "
                 "change of the onset as it doubles:\n\n"
                 + table(["fine rows", "coarsest spacing", "atoms", "onset strain",
                          "against the deepest band", "wall (s)"], rows))
    text += _deep_pulloff()
    return text + ("\nWall times were measured with other runs sharing the two cores; the uniform "
                   "JKR record is older than the graded run (see its provenance).\n")
