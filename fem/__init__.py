"""Continuum FEM solver (scikit-fem) for the plane-strain neo-Hookean bodies of this project.

    W(F) = G/2 (I1 - 2) - G ln J + lam/2 (ln J)^2          (fem.material)

Modules: material (energy and its derivatives), mesh (graded rectangles with a film),
solid (mixed Taylor-Hood u-p or displacement-only discretisation, vectorised assembly),
constraints (Dirichlet and periodic ties: u = S z + g(t)), newton (energy-descent Newton with
load stepping), uniaxial (the homogeneous patch test), export (VTU output), wrinkle (bilayer
wrinkling: onset and post-buckling path), adhesion_term (distributed adhesion to a rigid
cylinder), indent (the JKR indentation problem of a block), pulloff (the wrinkled bilayer
compressed and ready to be indented); their paths in depth are followed by the caller.
Only scikit-fem, numpy, scipy and meshio are used here.
"""
from .constraints import Constraints
from .material import NeoHookean
from .mesh import BodyMesh, graded_rectangle, rectangle
from .newton import (EnergyTerm, LinearLoad, NewtonOptions, NewtonSolver, Solution, SolverFailed,
                     State, StepRecord)
from .solid import Solid
from .uniaxial import solve_uniaxial

__all__ = ["NeoHookean", "BodyMesh", "graded_rectangle", "rectangle", "Solid", "Constraints",
           "EnergyTerm", "LinearLoad", "NewtonOptions", "NewtonSolver", "Solution", "SolverFailed",
           "State", "StepRecord", "solve_uniaxial"]
