"""VTU output of a solved state (meshio).

Written on the P2 nodes as quadratic triangles (VTK ``triangle6``; P1 displacement:
``triangle``):

* point data ``displacement`` (3 components, z = 0, so ParaView's "Warp By Vector" works);
* cell data, element averages over the quadrature points: ``pressure`` (the mixed field p,
  the Kirchhoff mean stress ``lam ln J`` at equilibrium; for the displacement formulation
  ``lam ln J`` itself), ``J``, ``sigma_yy`` (Cauchy), and ``material`` (0 substrate, 1 film).
"""
from __future__ import annotations

import meshio
import numpy as np

from .solid import Solid

__all__ = ["state_fields", "write_vtu"]


def state_fields(solid: Solid, u, p=None):
    """Element-averaged pressure, J and Cauchy sigma_yy of a state (arrays of length E)."""
    F = solid.deformation_gradient(u)
    J = solid.jacobian(F)
    if solid.mixed:
        pressure_q = solid.pressure_at_quadrature(p)
    else:
        pressure_q = solid.lam * np.log(J)
    sigma = solid.cauchy_stress(u, p)
    return {
        "pressure": solid.element_average(pressure_q),
        "J": solid.element_average(J),
        "sigma_yy": solid.element_average(sigma[..., 1, 1]),
    }


def write_vtu(path, solid: Solid, u, p=None):
    """Write the state (u, p) of ``solid`` to a .vtu file at ``path``."""
    points = np.column_stack([solid.node_positions, np.zeros(solid.n_nodes)])
    cell_type = "triangle6" if solid.degree == 2 else "triangle"
    cells = [(cell_type, solid.basis.element_dofs.T.astype(np.int64))]
    disp = np.column_stack([u.reshape(-1, 2), np.zeros(solid.n_nodes)])
    fields = state_fields(solid, u, p)
    cell_data = {name: [values] for name, values in fields.items()}
    cell_data["material"] = [solid.body.material_id.astype(np.int32)]
    meshio.write(str(path), meshio.Mesh(points, cells, point_data={"displacement": disp},
                                        cell_data=cell_data))
    return path
