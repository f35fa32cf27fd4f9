"""Scene `uniaxial`: plane-strain stretch of a block, free top and bottom (a patch test).

Both solvers must reproduce `references.uniaxial_plane_strain` exactly: the lattice because its
energy is W(F) A0 for any affine state, the FEM because the state is homogeneous.
"""
from __future__ import annotations

from .scenes import Parameter, Scene


def _run_lattice(p):
    from lattice.uniaxial import stretch_block

    out = stretch_block(p["G"], p["lam"], p["L"], p["H"], p["stretch"],
                        force_tolerance=p["ftol"], min_style=p["min_style"])
    result = {k: out[k] for k in ("stretch", "lateral_stretch", "nominal_stress")}
    size = {"atoms": out["atoms"], "force_evaluations": out["force_evaluations"],
            "iterations": out["iterations"]}
    return result, size


def _run_fem(p):
    from fem.uniaxial import solve_uniaxial

    out = solve_uniaxial(p["G"], p["lam"], p["L"], p["H"], p["stretch"],
                         formulation=p["formulation"])
    result = {k: out[k] for k in ("stretch", "lateral_stretch", "nominal_stress")}
    size = {"dofs": out["dofs"], "newton_iterations": out["newton_iterations"]}
    return result, size


UNIAXIAL = Scene(
    name="uniaxial",
    doc="Block stretched or compressed in x, free top and bottom, plane strain.",
    parameters=(
        Parameter("G", 2.0, "e/r0^2", "shear modulus", minimum=0),
        Parameter("lam", 40.0, "e/r0^2", "Lame's first constant", minimum=0),
        Parameter("L", 10, "r0", "reference length (whole lattice spacings)", kind=int, minimum=0),
        Parameter("H", 10, "r0", "reference height (whole lattice spacings)", kind=int, minimum=0),
        Parameter("stretch", 1.3, "", "imposed stretch in x", minimum=0),
        Parameter("ftol", 1e-10, "G r0", "minimiser tolerance on the largest force component",
                  minimum=0, solvers=("lattice",)),
        Parameter("min_style", "cg", "", "LAMMPS minimiser", kind=str,
                  choices=("cg", "fire", "hftn", "sd"), solvers=("lattice",)),
        Parameter("formulation", "mixed", "", "FEM formulation", kind=str,
                  choices=("mixed", "displacement"), solvers=("fem",)),
    ),
    result_keys=("stretch", "lateral_stretch", "nominal_stress"),
    runners={"lattice": _run_lattice, "fem": _run_fem},
)
