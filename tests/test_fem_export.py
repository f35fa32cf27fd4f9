"""A solved state can be written to VTU and read back with its fields."""
import meshio
import numpy as np

from fem import Constraints, LinearLoad, NeoHookean, NewtonSolver, Solid, rectangle
from fem.export import write_vtu


def test_vtu_holds_displacement_pressure_J_and_sigma_yy(tmp_path):
    body = rectangle(1.0, 1.0, 2, 4, film_thickness=0.5)
    solid = Solid(body, {"substrate": NeoHookean(2.0, 40.0), "film": NeoHookean(20.0, 400.0)})
    c = Constraints(solid.n_u).fix(solid.node_dofs(solid.boundary_nodes("bottom")), 0.0)
    f = solid.surface_load("top", lambda x, y: (0 * x, -0.2 + 0 * x))
    state = NewtonSolver(solid, c, terms=[LinearLoad(f)]).solve().state
    path = write_vtu(tmp_path / "state.vtu", solid, state.u, state.p)
    mesh = meshio.read(path)
    assert mesh.cells[0].type == "triangle6"
    assert np.allclose(mesh.point_data["displacement"][:, :2], state.u.reshape(-1, 2))
    for name in ("pressure", "J", "sigma_yy", "material"):
        assert mesh.cell_data[name][0].shape == (body.n_elements,)
    # a uniform dead pressure 0.2 on top: sigma_yy is about -0.2 throughout
    assert np.allclose(mesh.cell_data["sigma_yy"][0], -0.2, rtol=0.2)
