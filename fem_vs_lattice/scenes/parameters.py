"""Parameter groups that several scenes declare identically (paper symbols, units, bounds)."""
from __future__ import annotations

from fem_vs_lattice.scenes.base import Parameter, SceneError


def bilayer_parameters(h):
    """Film on substrate (paper Sec. 3 and 5): the paper's moduli, film thickness `h` rows."""
    return (
        Parameter("Gs", 2.0, "e/r0^2", "substrate shear modulus", minimum=0),
        Parameter("lam_s", 40.0, "e/r0^2", "substrate Lame lambda", minimum=0),
        Parameter("Gf", 200.0, "e/r0^2", "film shear modulus", minimum=0),
        Parameter("lam_f", 4000.0, "e/r0^2", "film Lame lambda", minimum=0),
        Parameter("h", h, "r0", "film thickness (element rows)", kind=int, minimum=0),
    )


def adhesion_parameters(eps):
    """The indenter's Lennard-Jones particles (paper Sec. 4 and 5): well depth `eps`."""
    return (
        Parameter("eps", eps, "e", "L-J well depth", minimum=0),
        Parameter("sigma", 1.5, "r0", "L-J length", minimum=0),
        Parameter("rc", 6.0, "r0", "L-J cutoff", minimum=0),
    )


def check_adhesion(p):
    """The rules between the indenter's parameters that every adhesion scene shares: rc > sigma,
    and a travel that brings the indenter within the cutoff of the surface it starts
    ``initial_gap`` above (contact itself needs about max_depth > initial_gap)."""
    if not p["rc"] > p["sigma"]:
        raise SceneError(f"cutoff rc = {p['rc']} must exceed sigma = {p['sigma']}")
    if not p["max_depth"] > p["initial_gap"] - p["rc"]:
        raise SceneError(f"max_depth = {p['max_depth']} never brings the indenter within the cutoff "
                         f"rc = {p['rc']} of the surface, which it starts initial_gap = "
                         f"{p['initial_gap']} above: need max_depth > initial_gap - rc = "
                         f"{p['initial_gap'] - p['rc']:g} (contact needs about max_depth > initial_gap)")


def grading_parameters(fine_rows_doc):
    """The graded lattice (`lattice.builders.Grading`), lattice only: ``coarsest_spacing`` 1 is the
    uniform lattice; ``fine_rows_doc`` says what the scene's spacing-1 rows hold."""
    return (
        Parameter("coarsest_spacing", 1, "r0", "lattice spacing of the deepest rows, a power of "
                  "two dividing L; 1: the uniform lattice; above 1: a graded lattice (Newton "
                  "only; lattice.builders.Grading)", kind=int, minimum=0, solvers=("lattice",)),
        Parameter("fine_rows", 20, "r0", f"graded lattice: {fine_rows_doc}", kind=int, minimum=0,
                  solvers=("lattice",)),
        Parameter("transition_rows", 4, "", "graded lattice: rows of each spacing between 1 "
                  "and coarsest_spacing", kind=int, minimum=0, solvers=("lattice",)),
    )


def lattice_grading(p):
    """The lattice's `lattice.builders.Grading` from the parameters of `grading_parameters`;
    None (the uniform lattice) for coarsest_spacing 1."""
    from lattice.builders import Grading

    if p["coarsest_spacing"] == 1:
        return None
    return Grading(p["fine_rows"], p["coarsest_spacing"], p["transition_rows"])


def check_grading(p, layer_rows, reach, periodic_x=False):
    """Rules of a graded lattice (`lattice_grading`; nothing to check for the uniform one): Newton
    only (`lattice.relax.check_min_style`: LAMMPS's minimisers cannot keep the hanging nodes
    tied), the fine band at least ``reach`` rows deep (every solid atom the indenter's pairs can
    reach: the L-J law acts on the paper's spacing-1 lattice only), and a layout of the layers
    ``layer_rows`` (from the bottom) that fits L x H (`lattice.builders.graded_layout`)."""
    grading = lattice_grading(p)
    if grading is None:
        return
    from lattice.builders import graded_layout
    from lattice.relax import check_min_style

    check_min_style(p["min_style"], tied=True)
    if grading.fine_rows < reach:
        raise SceneError(f"fine_rows = {grading.fine_rows} is too shallow: the indenter's pairs "
                         f"reach rc + (deepest travel below the surface) = {reach:g} rows below "
                         f"the surface, all of which must be of spacing 1")
    graded_layout(p["L"], p["H"], layer_rows, grading, periodic_x=periodic_x)


def bilayer_atoms(p, H):
    """Atoms of the lattice's periodic bilayer L wide and ``H`` rows deep, uniform or graded by the
    parameters' grading (`lattice_grading`; a graded one is built to count them: numpy, far
    cheaper than any run)."""
    grading = lattice_grading(p)
    if grading is None:
        return p["L"] * (H + 1)
    from lattice.builders import Material, graded_bilayer

    return graded_bilayer(p["L"], H, p["h"], Material(p["Gs"], p["lam_s"]), Material(p["Gf"], p["lam_f"]),
                          grading).n_atoms


def grading_record(grading, H):
    """The record's statement of a lattice ``grading`` over ``H`` rows: its parameters and bands
    (spacing, rows) from the bottom; None for the uniform lattice."""
    from lattice.builders import graded_bands

    if grading is None:
        return None
    return {"fine_rows": grading.fine_rows, "transition_rows": grading.transition_rows,
            "coarsest_spacing": grading.coarsest_spacing,
            "bands_from_bottom": [list(b) for b in graded_bands(H, grading)]}
