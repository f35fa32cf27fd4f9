"""Graded meshes: the film is resolved, the grading is as asked, bad input is refused."""
import numpy as np
import pytest

from fem.mesh import graded_rectangle, rectangle


def areas(mesh):
    x = mesh.p[:, mesh.t]
    return 0.5 * ((x[0, 1] - x[0, 0]) * (x[1, 2] - x[1, 0]) - (x[0, 2] - x[0, 0]) * (x[1, 1] - x[1, 0]))


def test_graded_bilayer_mesh_covers_the_body_with_a_resolved_film():
    body = graded_rectangle(337, 300, surface_size=1.0, bulk_size=30, film_thickness=2, periodic=True)
    a = areas(body.mesh)
    assert np.all(a > 0)
    assert np.isclose(a.sum(), 337 * 300)
    assert body.min_film_layers() >= 2
    film = body.mesh.subdomains["film"]
    assert np.isclose(a[film].sum(), 337 * 2)
    # fine at the surface, coarse deep down
    y_c = body.mesh.p[1, body.mesh.t].mean(axis=0)
    assert a[y_c > 299].max() < 1.0 and a[y_c < 30].min() > 50.0
    # periodic in x: left and right boundary nodes at the same heights
    p = body.mesh.p
    yl = np.sort(p[1, np.isclose(p[0], 0)])
    yr = np.sort(p[1, np.isclose(p[0], 337)])
    assert np.allclose(yl, yr)


def test_contact_zone_is_refined_in_x():
    body = graded_rectangle(1000, 800, surface_size=4, bulk_size=80, contact_zone=(0, 100), contact_size=0.5)
    p = body.mesh.p
    top_x = np.sort(p[0, np.isclose(p[1], 800)])
    dx = np.diff(top_x)
    assert np.allclose(dx[top_x[:-1] < 99], 0.5)
    assert dx.max() <= 4 * 1.01 and dx[-1] > 2.0
    assert np.isclose(areas(body.mesh).sum(), 1000 * 800)


@pytest.mark.parametrize("kwargs, message", [
    (dict(L=0, H=1, surface_size=0.1), "L must be a positive"),
    (dict(L=1, H=-1, surface_size=0.1), "H must be a positive"),
    (dict(L=1, H=1, surface_size=0.1, film_thickness=1.5), "film thicker than the body"),
    (dict(L=1, H=1, surface_size=0.1, film_thickness=1.0), "film thicker than the body"),
    (dict(L=1, H=1, surface_size=0.1, film_thickness=-0.1), "film_thickness must be a positive"),
    (dict(L=1, H=1, surface_size=0.0), "surface_size must be a positive"),
    (dict(L=1, H=1, surface_size=2.0), "surface_size=2.0 must be <= min"),
    (dict(L=1, H=1, surface_size=0.1, bulk_size=0.01), "bulk_size=0.01 must be >= surface_size"),
    (dict(L=1, H=1, surface_size=0.1, growth=0.5), "growth must be in"),
    (dict(L=1, H=1, surface_size=0.1, film_thickness=0.2, film_layers=1), "film_layers must be"),
    (dict(L=1, H=1, surface_size=0.1, contact_zone=(0.5, 0.2)), "contact_zone"),
    (dict(L=1, H=1, surface_size=0.1, contact_zone=(0, 0.5), contact_size=0.5), "contact_size"),
    (dict(L=1e6, H=1, surface_size=1e-4, coarsen=False), "elements"),
])
def test_bad_mesh_input_is_refused_with_a_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        graded_rectangle(**kwargs)


def test_uniform_rectangle_validation():
    with pytest.raises(ValueError, match="nx must be an integer"):
        rectangle(1, 1, 0, 4)
    with pytest.raises(ValueError, match="film thicker"):
        rectangle(1, 1, 4, 4, film_thickness=2.0)
    body = rectangle(1, 1, 4, 8, film_thickness=0.25)
    assert body.min_film_layers() == 2
