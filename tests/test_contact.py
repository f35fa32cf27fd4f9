"""The shared contact half-width: the edge is where the gap passes the most tensile gap."""
import numpy as np
import pytest

from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
from fem_vs_lattice.physics.contact import contact_edge_gap, contact_half_width


def test_edge_gap_is_the_most_tensile_gap():
    law = lattice_adhesion_law(0.5, 1.5, 6.0)
    g = contact_edge_gap(law)
    assert law.equilibrium_gap < g < law.rc
    assert law.traction(g) < law.traction(g - 0.01) and law.traction(g) < law.traction(g + 0.01)


def test_parabolic_gap_gives_the_geometric_half_width():
    R, g0, edge = 200.0, 1.2, 1.8
    x = np.linspace(-60, 60, 1201)
    gap = g0 + x**2 / (2 * R)
    expected = np.sqrt(2 * R * (edge - g0))
    assert contact_half_width(x, gap, edge) == pytest.approx(expected, rel=1e-4)
    # half model (mirror symmetry) gives the same
    assert contact_half_width(x[x >= 0], gap[x >= 0], edge) == pytest.approx(expected, rel=1e-4)
    assert contact_half_width(x, gap + 5.0, edge) == 0.0
