"""The `wrinkle` scene on a graded lattice (`coarsest_spacing` > 1): the same wrinkles as the
uniform lattice on the same cell, the record's grading and atoms, and the layouts it refuses."""
import numpy as np
import pytest

from fem_vs_lattice.scenes.base import SceneError
from fem_vs_lattice.scenes.registry import get_scene

# two wrinkles of the paper's bilayer (Gf/Gs = 100, h = 2) on an 84 x 40 cell, to 0.036: the
# graded lattice has the default 20 fine rows, 4 rows of spacing 2, spacing 4 below (84 = 21 x 4)
CELL = {"L": 84, "lattice_H": 40, "strain_max": 0.036, "strain_step": 0.004}
GRADED = {**CELL, "coarsest_spacing": 4}
#: a strain on both paths' fine steps, past onset by about half of it
AMPLITUDE_STRAIN = 0.034


@pytest.fixture(scope="module")
def uniform_and_graded():
    scene = get_scene("wrinkle")
    return scene.run("lattice", CELL), scene.run("lattice", GRADED)


def _amplitude_at(record, strain):
    """The amplitude curve interpolated to `strain` (the two paths' strains follow their own
    onsets, so they differ by the onsets' difference)."""
    c = record["result"]["amplitude_curve"]
    return float(np.interp(strain, c["strain"], c["amplitude"]))


def test_graded_scene_wrinkles_as_the_uniform_one(uniform_and_graded):
    uniform, graded = uniform_and_graded
    u, g = uniform["result"], graded["result"]
    # measured: onset 0.0230659 against 0.0230615 (+0.019 %); amplitude at 0.034 1.39292 against
    # 1.39596 (-0.22 %); 1,995 atoms against 3,444
    assert g["critical_strain"] == pytest.approx(u["critical_strain"], rel=1e-3)
    assert _amplitude_at(graded, AMPLITUDE_STRAIN) == pytest.approx(
        _amplitude_at(uniform, AMPLITUDE_STRAIN), rel=5e-3)
    assert (g["n_waves"], g["wave_count_at_end"]) == (u["n_waves"], u["wave_count_at_end"]) == (2, 2)
    assert g["period_doubling_strain"] is None
    # the wrinkles' phase is nearly neutral (along it the energy falls by less than its
    # round-off): Newton treats it as neutral and finishes every strain without L-BFGS
    # (`newton_min.newton_minimize`; the fall-back itself: tests/test_lattice_graded.py)
    assert graded["size"]["newton"]["fallbacks"] == 0


def test_graded_record_states_its_grading_and_the_estimated_atoms(uniform_and_graded):
    uniform, graded = uniform_and_graded
    scene = get_scene("wrinkle")
    assert uniform["size"]["grading"] is None
    assert uniform["size"]["atoms"] == scene.estimate("lattice", uniform["params"])["atoms"] == 84 * 41
    grading = graded["size"]["grading"]
    assert grading == {"fine_rows": 20, "transition_rows": 4, "coarsest_spacing": 4,
                       "bands_from_bottom": [[4, 3], [2, 4], [1, 20]]}
    assert graded["size"]["atoms"] == scene.estimate("lattice", graded["params"])["atoms"] == 1995


@pytest.mark.parametrize("overrides, message", [
    ({**GRADED, "min_style": "cg"}, "relaxed by Newton only"),
    ({**GRADED, "fine_rows": 40}, "H = 40 is too small for Grading(fine_rows=40"),
    ({**GRADED, "coarsest_spacing": 8}, "L = 84 must be a multiple of the coarsest spacing 8"),
    ({**GRADED, "coarsest_spacing": 6}, "coarsest_spacing must be a power of two"),
], ids=["cg", "fine rows deeper than the cell", "L not a multiple", "not a power of two"])
def test_a_graded_layout_that_cannot_be_built_is_refused_before_any_work(overrides, message):
    with pytest.raises(SceneError, match=message.replace("(", r"\(")):
        get_scene("wrinkle").resolve("lattice", overrides)

