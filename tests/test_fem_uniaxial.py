"""The FEM reproduces the homogeneous plane-strain uniaxial state exactly, locking free."""
import pytest

from fem.uniaxial import solve_uniaxial
from fem_vs_lattice.physics.references import uniaxial_plane_strain


@pytest.mark.parametrize("lam", [40.0, 2e5])          # lam/G = 20 and 1e5 with G = 2
@pytest.mark.parametrize("stretch", [0.75, 1.3])
@pytest.mark.parametrize("formulation", ["mixed", "displacement"])
def test_homogeneous_stretch_and_compression_match_the_closed_form(formulation, stretch, lam):
    G = 2.0
    fem = solve_uniaxial(G, lam, L=1.0, H=1.0, stretch=stretch, formulation=formulation)
    ref = uniaxial_plane_strain(G, lam, stretch)
    assert fem["nominal_stress"] == pytest.approx(ref["nominal_stress"], rel=1e-8)
    assert fem["lateral_stretch"] == pytest.approx(ref["lateral_stretch"], rel=1e-8)
    assert fem["stretch"] == stretch
    assert fem["load_steps"][-1] == 1.0
    assert all(n >= 1 for n in fem["newton_iterations"][1:])
    assert fem["dofs"] > 0 and fem["min_J"] > 0


@pytest.mark.parametrize("lam", [2.0, 2e6])           # lam/G = 1 and 1e6
def test_mixed_formulation_is_exact_over_the_whole_lam_range(lam):
    for stretch in (0.75, 1.3):
        fem = solve_uniaxial(2.0, lam, L=1.0, H=1.0, stretch=stretch)
        ref = uniaxial_plane_strain(2.0, lam, stretch)
        assert fem["nominal_stress"] == pytest.approx(ref["nominal_stress"], rel=1e-8)


def test_bad_uniaxial_input_is_refused():
    with pytest.raises(ValueError, match="positive finite"):
        solve_uniaxial(-1.0, 40.0, 1.0, 1.0, 1.1)
    with pytest.raises(ValueError, match="stretch must be"):
        solve_uniaxial(2.0, 40.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="formulation must be"):
        solve_uniaxial(2.0, 40.0, 1.0, 1.0, 1.1, formulation="hybrid")
