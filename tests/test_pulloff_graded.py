"""The `pulloff` scene on a graded lattice (`coarsest_spacing` > 1): the uniform lattice's pull-off
on a deep cell, the record's grading, the paper's cell sized from its own atoms, and the layouts it
refuses before any work."""
import pytest

from fem_vs_lattice import memory
from fem_vs_lattice.scenes.base import SceneError
from fem_vs_lattice.scenes.registry import get_scene

PULLOFF = get_scene("pulloff")
#: the small cross-check scene (84 x 20, two wrinkles of h = 2 at strain 0.08, R = 30) on a body
#: 100 deep; the graded lattice: 20 fine rows, 4 rows of spacing 2, 18 of spacing 4 (84 = 21 x 4)
DEEP = dict(h=2, L=84, H=100, R=30.0, eps=0.5, strain=0.08, max_depth=4.5)
GRADED = {**DEEP, "coarsest_spacing": 4}


def test_the_paper_cell_graded_is_sized_from_its_own_atoms_and_fits_where_the_uniform_does_not(
        monkeypatch):
    monkeypatch.setattr(memory, "available_bytes", lambda: 2.0**30)
    sizes = {name: memory.with_memory(PULLOFF.estimate("lattice", PULLOFF.resolve("lattice", ov)))
             for name, ov in (("uniform", {}), ("graded", {"L": 2032, "coarsest_spacing": 16}))}
    assert sizes["uniform"]["atoms"] == 2022 * 1001 and not memory.fits(sizes["uniform"])
    # element rows from the top: 20 of spacing 1, 4 of 2, 5 each of 4 and 8, 57 of 16
    assert sizes["graded"]["atoms"] == 57785 and memory.fits(sizes["graded"])


@pytest.mark.parametrize("overrides, message", [
    ({"L": 2032, "coarsest_spacing": 16, "min_style": "cg"}, "cannot keep a graded lattice's hanging nodes"),
    ({"coarsest_spacing": 4}, "L = 2022 must be a multiple of the coarsest spacing 4"),
    ({"L": 2032, "coarsest_spacing": 16, "fine_rows": 10}, "fine_rows = 10 is too shallow"),
], ids=["cg", "L not a multiple", "fine rows shallower than the pairs reach"])
def test_a_graded_cell_that_cannot_be_run_is_refused_before_any_work(overrides, message):
    with pytest.raises(SceneError, match=message):
        PULLOFF.resolve("lattice", overrides)


@pytest.mark.slow
def test_the_graded_cell_gives_the_uniform_cells_pull_off_and_states_its_grading():
    uniform, graded = PULLOFF.run("lattice", DEEP), PULLOFF.run("lattice", GRADED)
    assert uniform["size"]["grading"] is None
    assert graded["size"]["grading"] == {"fine_rows": 20, "transition_rows": 4, "coarsest_spacing": 4,
                                         "bands_from_bottom": [[4, 18], [2, 4], [1, 20]]}
    assert graded["size"]["atoms"] < 0.3 * uniform["size"]["atoms"]
    u, g = uniform["result"], graded["result"]
    # measured (reports/graded.md): pull-off 13.0280 against 13.0291 (-0.008 %), flat 19.6611
    # against 19.6584 (+0.014 %), normalized -0.02 %; 2,357 atoms against 8,531: within the
    # graded lattice's 0.3 % target, the solid sliding free in x (a bottom atom held in x made the
    # flat -0.30 %)
    assert u["pull_off_force"] > 5.0
    for key in ("pull_off_force", "flat_pull_off_force", "normalized_pull_off"):
        assert g[key] == pytest.approx(u[key], rel=3e-3)
    assert g["max_contacts"] == u["max_contacts"]
    # the flat path's pull-in: where it starts (to the smallest depth step) and the force it
    # releases in all (measured -11.048 in one jump against -0.564 and -10.449 in two)
    pull_in = [[j for j in r["flat"]["force_jumps"] if j["size"] < 0] for r in (u, g)]
    assert pull_in[1][0]["depth"] == pytest.approx(pull_in[0][0]["depth"], abs=0.01)
    assert sum(j["size"] for j in pull_in[1]) == pytest.approx(sum(j["size"] for j in pull_in[0]), rel=1e-2)
