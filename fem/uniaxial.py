r"""Plane-strain uniaxial stretch of a block: the FEM patch test against the closed form.

Block [0, L] x [0, H], one material. The left edge is held in x (u_x = 0), the right edge is
moved to x = stretch L (u_x = (stretch - 1) L t, load parameter t from 0 to 1), top and bottom
are free, and the node at (0, 0) is held in y. The exact solution is homogeneous,
F = diag(stretch, lateral_stretch), and both formulations reproduce it exactly (it lies in the
P2 / P1 spaces), so the nominal stress

.. math::

    P_{xx} = \frac{1}{H} \sum_{a \in \text{right edge}} f^{int}_{a,x}

(reaction of the right edge per unit reference height) and the lateral stretch (mean
``1 + u_y / y`` on the top edge) must match ``fem_vs_lattice.physics.references.uniaxial_plane_strain``
to the solver tolerance.
"""
from __future__ import annotations

import numpy as np

from .constraints import Constraints
from .material import NeoHookean
from .mesh import rectangle
from .newton import NewtonOptions, NewtonSolver
from .solid import Solid

__all__ = ["solve_uniaxial"]


def solve_uniaxial(G, lam, L, H, stretch, formulation="mixed", *, nx=4, ny=4, degree=2,
                   options: NewtonOptions | None = None, dt=None):
    """Solve the uniaxial block; returns dict(stretch, lateral_stretch, nominal_stress, dofs,
    newton_iterations (per accepted step), load_steps (t after each accepted step),
    n_cuts, min_J, unstable_directions (negative Hessian eigenvalues at the solution),
    solution (the :class:`~fem.newton.Solution`))."""
    material = NeoHookean(G, lam)
    stretch = float(stretch)
    if not np.isfinite(stretch) or stretch <= 0:
        raise ValueError(f"stretch must be a positive finite number, got {stretch!r}")
    body = rectangle(L, H, nx, ny)
    solid = Solid(body, material, formulation=formulation, degree=degree)
    left, right = solid.boundary_nodes("left"), solid.boundary_nodes("right")
    origin = solid.nodes_where(lambda x, y: (np.abs(x) < 1e-12 * L) & (np.abs(y) < 1e-12 * H))
    c = Constraints(solid.n_u)
    c.fix(solid.node_dofs(left, 0), 0.0)
    c.fix(solid.node_dofs(right, 0), lambda t: t * (stretch - 1.0) * body.L)
    c.fix(solid.node_dofs(origin, 1), 0.0)
    solver = NewtonSolver(solid, c, options=options)
    sol = solver.solve(t_end=1.0, dt=dt)
    state = sol.state
    f_int = solver.internal_force(state)
    nominal_stress = f_int[solid.node_dofs(right, 0)].sum() / body.H
    top = solid.boundary_nodes("top")
    lateral = 1.0 + np.mean(state.u[solid.node_dofs(top, 1)]) / body.H
    return {
        "stretch": stretch,
        "lateral_stretch": float(lateral),
        "nominal_stress": float(nominal_stress),
        "dofs": solver.n_unknowns,
        "newton_iterations": sol.newton_iterations,
        "load_steps": sol.load_steps,
        "n_cuts": sol.n_cuts,
        "min_J": min(s.min_J for s in sol.accepted_steps),
        # negative eigenvalues of the energy Hessian at the solution (None: not known)
        "unstable_directions": solver.unstable_directions(state),
        "solution": sol,
    }
