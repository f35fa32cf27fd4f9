"""Wrinkling of the lattice bilayer: the Hessian onset and the amplitude growth agree."""
import pytest

from fem_vs_lattice.registry import get_scene
from fem_vs_lattice.references import wrinkle_onset_strain


@pytest.fixture(scope="module")
def small_wrinkle():
    # two wrinkles of the paper's bilayer on a shallow cell
    return get_scene("wrinkle").run("lattice", {"L": 84, "lattice_H": 30, "strain_max": 0.036,
                                                "strain_step": 0.004})


def test_lattice_onset_from_hessian_matches_amplitude_growth(small_wrinkle):
    r = small_wrinkle["result"]
    assert r["n_waves"] == 2
    assert r["critical_strain_from_amplitude"] == pytest.approx(r["critical_strain"], rel=0.02)


def test_lattice_onset_is_near_the_classical_formula(small_wrinkle):
    # Eq. 3 is for an incompressible half space under a thin plate; the lattice film is 2 rows
    assert small_wrinkle["result"]["critical_strain"] == pytest.approx(
        wrinkle_onset_strain(2.0, 200.0), rel=0.08)


def test_no_period_doubling_right_after_onset(small_wrinkle):
    assert small_wrinkle["result"]["period_doubling_strain"] is None
