r"""Indentation of a rigid adhesive cylinder on a neo-Hookean substrate (paper Sec. 4): the
discretised problem.

Plane strain, substrate only. Block [0, L] x [0, H]: bottom fixed, sides held in x. The indenter
(radius ``R``) starts with its lowest point ``initial_gap`` above the surface and moves in
displacement control; its depth ``d`` (positive down, 0 at the start) is the load parameter
``t`` of :class:`fem.newton.NewtonSolver`, so the centre is ``c(d) = (x_axis, H + initial_gap + R - d)``.
The adhesion is the distributed interaction (Ea) of :mod:`fem.adhesion_term`; the total energy

.. math::

    E(u; d) = \Pi(u) + \int_{\Gamma_{top}} \phi\big(|x(X) - c(d)| - R\big)\,dX

is minimised at every depth. The indenter force is its work conjugate,
``P = dE/dd = -dE_adh/dc_y`` (``P > 0`` compressive, the paper's Eq. 4).

Mirror symmetry (``symmetric=True``): a symmetric indenter on a symmetric block has a symmetric
equilibrium path, so only x in [0, L/2] is meshed with u_x = 0 on the axis x = 0 (exact, unless a
symmetry-breaking bifurcation occurred, which the full model would show); energies and forces are
doubled.

This module builds the :class:`IndentationProblem` (also made by :mod:`fem.pulloff` for the
wrinkled bilayer); the path in depth (approach, retraction, snaps) is followed by the caller,
one equilibrium per depth (``NewtonSolver.equilibrate``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .adhesion_term import CylinderAdhesion
from .constraints import Constraints
from .material import NeoHookean
from .mesh import graded_rectangle
from .newton import NewtonOptions, NewtonSolver
from .solid import Solid

__all__ = ["IndentationMesh", "IndentationProblem", "indentation_problem", "default_newton_options"]


@dataclass
class IndentationMesh:
    """Graded mesh: ``contact_size`` (x spacing and first row height) for |x - x_axis| below
    ``contact_zone`` (default :meth:`default_contact_zone`), growing by ``growth`` to
    ``surface_size`` along the surface and to ``bulk_size`` (default H/8) with depth.

    The defaults are the coarsest measured to change the pull-off force of the paper's R = 200
    case by less than 0.2 % (against contact_size 0.5 / growth 1.25: twice the unknowns)."""

    contact_size: float = 1.0
    contact_zone: float | None = None
    surface_size: float = 20.0
    bulk_size: float | None = None
    growth: float = 1.4
    n_quadrature: int = 8           # Gauss points per surface facet for the adhesion integral

    @staticmethod
    def default_contact_zone(R):
        """0.3 R + 20: covers 1.5 x the largest contact half-width of the runs in this project
        (R = 20-400, depths to a compressive force of about the pull-off magnitude)."""
        return 0.3 * R + 20.0


@dataclass
class IndentationProblem:
    """The assembled pieces: body, constraints, adhesion term, solver, indenter geometry
    (:func:`indentation_problem` for the homogeneous block, :mod:`fem.pulloff` for the wrinkled
    bilayer); ``modulus`` is the shear modulus setting the default force scale of the depth
    steps (the block's G, the substrate's for a bilayer)."""

    solid: Solid
    constraints: Constraints
    adhesion: CylinderAdhesion
    solver: NewtonSolver
    x_axis: float
    symmetry_factor: float           # 2 for the half model, 1 for the full one
    contact_zone: float
    initial_gap: float
    R: float
    modulus: float


def default_newton_options():
    """Newton settings of an indentation problem's solver, a fail-fast corrector: equilibrium to
    |R| <= 1e-5 of the force scale, at most 10 iterations, no cuts inside the solver
    (the caller steps the depth) and no Levenberg-Marquardt shift: an iterate whose Newton step is
    not a descent direction has an indefinite tangent, which on the way to a stable equilibrium
    near the predictor means the stable branch has ended there (a fold: pull-in, pull-off, a
    wrinkle letting go); shifted steps would only slide along the unstable mode for the rest of the
    iterations. The run fails at once and the caller shortens the step or, at the located end of
    the branch, descends with shifts (``fem_vs_lattice.paths.fem_indentation.descent_options``).
    The factorisations this saves are counted by the case ``fem-pulloff-small`` of
    ``fem_vs_lattice.studies.benchmarks.paths``.

    SuperLU's minimum-degree ordering of A^T + A, not the geometric nested dissection: these
    meshes put most unknowns in a few fine rows under the indenter, and the dissection, cutting
    the bounding box across its longer (vertical) side at the unknowns' median height, cuts
    along those rows. Entries of the factors of the first tangent (paper domain 1000 x 800
    unless named, default mesh), nested dissection against minimum degree: R = 20 on 46 x 24
    3.0e5 / 3.4e4; R = 50 on 100 x 50 7.0e5 / 9.4e4; R = 200 1.1e6 / 4.8e5; R = 400 1.8e6 /
    6.3e5; R = 4000 (fine zone over the whole top, 13,885 unknowns) 1.5e8 / 1.4e6.

    The tolerance: Newton's residual falls quadratically only below about 1e-2 (the adhesion
    law's stiffness changes across a predictor's error at the contact edges), then by orders of
    magnitude an iteration, so 1e-5 ends one or two iterations earlier than 1e-9 and leaves the
    pull-off forces and gamma fits within 1e-3 of theirs (cases ``fem-jkr-*`` of the paths
    benchmark, old core at 1e-9).

    The chord rule (`fem.newton.NewtonSolver._chord_allowed`) at a contraction of 0.01: past a
    step that cut the residual a hundredfold the last factorisation is used again: a chord step
    converges at about the contraction of the step before it, so at 0.01 it costs no extra
    iteration in practice, while a looser contraction's slower chord steps run into the
    10-iteration cap. It pays where a factorisation costs several tangent assemblies (the
    paper-size pull-off cell); the counts of ``fem-jkr-R200`` and ``fem-pulloff-paper`` of the
    paths benchmark show what it saves."""
    return NewtonOptions(rtol=1e-5, max_iterations=10, max_shifts=0, max_cuts=0, dt_initial=np.inf,
                         dt_max=np.inf, ordering="MMD_AT_PLUS_A", chord_contraction=0.01)


def indentation_problem(G, lam, R, law, L=1000.0, H=800.0, *, initial_gap=6.0, symmetric=True,
                        mesh: IndentationMesh | None = None, formulation="mixed", degree=2,
                        newton_options: NewtonOptions | None = None, gap_function=None):
    """Build the discretised indentation problem (see the module docstring). ``formulation``,
    ``degree``: of the block's :class:`~fem.solid.Solid` (P1 is displacement-only)."""
    mesh = mesh or IndentationMesh()
    for name, value in (("G", G), ("lam", lam), ("R", R), ("L", L), ("H", H), ("initial_gap", initial_gap)):
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    zone = mesh.default_contact_zone(R) if mesh.contact_zone is None else float(mesh.contact_zone)
    width = 0.5 * L if symmetric else float(L)
    x_axis = 0.0 if symmetric else 0.5 * L
    zone = min(zone, width if symmetric else 0.5 * L)
    contact = (0.0, zone) if symmetric else (x_axis - zone, x_axis + zone)
    surface_size = min(mesh.surface_size, width, H)
    contact_size = min(mesh.contact_size, surface_size)
    bulk_size = H / 8 if mesh.bulk_size is None else mesh.bulk_size
    body = graded_rectangle(width, H, surface_size=surface_size, contact_zone=contact,
                            contact_size=contact_size, growth=mesh.growth,
                            bulk_size=max(bulk_size, surface_size))
    solid = Solid(body, NeoHookean(G, lam), formulation=formulation, degree=degree)
    c = Constraints(solid.n_u)
    bottom = solid.boundary_nodes("bottom")
    sides = np.setdiff1d(np.concatenate([solid.boundary_nodes("left"), solid.boundary_nodes("right")]), bottom)
    c.fix(solid.node_dofs(bottom), 0.0)
    c.fix(solid.node_dofs(sides, 0), 0.0)          # sides held in x; on the axis this is the mirror condition
    top_of_indenter = H + initial_gap + R

    def center(depth):
        return np.array([x_axis, top_of_indenter - depth])

    adhesion = CylinderAdhesion(solid, law, R, center, n_quadrature=mesh.n_quadrature,
                                gap_function=gap_function)
    options = newton_options or default_newton_options()
    solver = NewtonSolver(solid, c, terms=[adhesion], options=options)
    return IndentationProblem(solid, c, adhesion, solver, x_axis, 2.0 if symmetric else 1.0, zone,
                              float(initial_gap), float(R), float(G))
