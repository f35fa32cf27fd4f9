"""Scene `uniaxial`: plane-strain stretch of a block, free top and bottom (a patch test).

Both solvers must reproduce `references.uniaxial_plane_strain` exactly: the lattice because its
energy is W(F) A0 for any affine state, the FEM because the state is homogeneous.
"""
from __future__ import annotations

from fem_vs_lattice.scenes.base import NoResult, Parameter, Scene

#: largest distance (r0) of a lattice atom from the affine state for the run to count as the
#: homogeneous patch-test state; the minimiser's tolerance leaves about 1e-9
HOMOGENEITY_TOLERANCE = 1e-4

#: what a compressed block that left the homogeneous state did, and where the other branch is
_OTHER_BRANCH = ("homogeneous plane-strain compression of a neo-Hookean block with free surfaces "
                 "loses stability at a surface instability (Biot's: stretch 0.544 for an "
                 "incompressible half-space, higher for a compressible block); the homogeneous branch "
                 "(references.uniaxial_plane_strain) is then a saddle and the stable branch a "
                 "creased or folded surface, which is no patch-test state")


def _run_lattice(p):
    from lattice.uniaxial import stretch_block

    out = stretch_block(p["G"], p["lam"], p["L"], p["H"], p["stretch"],
                        force_tolerance=p["ftol"], min_style=p["min_style"])
    if out["surface_overlaps"]:
        raise NoResult(f"the lattice folded at stretch {p['stretch']}: a free surface overlaps "
                       f"itself; {_OTHER_BRANCH}")
    if out["departure_from_affine"] > HOMOGENEITY_TOLERANCE:
        raise NoResult(f"the lattice left the homogeneous state at stretch {p['stretch']} (an atom "
                       f"{out['departure_from_affine']:.3g} from the affine map); {_OTHER_BRANCH}")
    result = {k: out[k] for k in ("stretch", "lateral_stretch", "nominal_stress")}
    result["checks"] = [f"homogeneous: every atom within {out['departure_from_affine']:.2g} of the "
                        f"affine map", "no free surface overlaps itself"]
    size = {"atoms": out["atoms"], "force_evaluations": out["force_evaluations"],
            "iterations": out["iterations"]}
    return result, size


def _run_fem(p):
    from fem.uniaxial import solve_uniaxial

    out = solve_uniaxial(p["G"], p["lam"], p["L"], p["H"], p["stretch"],
                         formulation=p["formulation"])
    if out["unstable_directions"]:
        raise NoResult(f"the homogeneous state at stretch {p['stretch']} is unstable "
                       f"({out['unstable_directions']} negative eigenvalues of the energy "
                       f"Hessian); {_OTHER_BRANCH}")
    result = {k: out[k] for k in ("stretch", "lateral_stretch", "nominal_stress")}
    result["checks"] = ["stable: no negative eigenvalue of the energy Hessian"
                        if out["unstable_directions"] == 0 else
                        "stability not known (the factorisation gave no inertia)"]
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
    size=lambda solver, p: {"atoms": (p["L"] + 1) * (p["H"] + 1)} if solver == "lattice" else {},
    writes_artefacts=False,
)
