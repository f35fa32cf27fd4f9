"""The `jkr` scene's graded lattice (parameters coarsest_spacing, fine_rows, transition_rows): the
spacing-1 lattice in the top rows over the whole width, coarser below, gives the uniform lattice's
pull-off; its size is said from the graded atom count, so the paper's domain is not refused."""
import pytest

from fem_vs_lattice import memory
from fem_vs_lattice.scenes.registry import get_scene

JKR = get_scene("jkr")
#: a block where both lattices are cheap: R = 20 on 48 x 32, 2 deep into contact
SMALL = dict(R=20.0, L=48, H=32, max_depth=7.5)
GRADED = dict(coarsest_spacing=4, fine_rows=12, transition_rows=2)


def test_the_paper_domain_graded_is_sized_from_its_own_atoms_and_fits_where_the_uniform_does_not(
        monkeypatch):
    monkeypatch.setattr(memory, "available_bytes", lambda: 2.0**30)
    sizes = {name: memory.with_memory(JKR.estimate("lattice", JKR.resolve("lattice", ov)))
             for name, ov in (("uniform", {}), ("graded", {"coarsest_spacing": 8}))}
    assert sizes["uniform"]["atoms"] == 801 * 1001 and not memory.fits(sizes["uniform"])
    # 21 fine rows of 1001 nodes, 4 + 1 of 501 and of 251, 94 of 126 (and the interfaces' nodes)
    assert sizes["graded"]["atoms"] == 36124 and memory.fits(sizes["graded"])


@pytest.mark.slow
def test_the_graded_lattice_gives_the_uniform_lattices_pull_off_and_states_its_grading():
    uniform = JKR.run("lattice", SMALL)
    graded = JKR.run("lattice", {**SMALL, **GRADED})
    assert uniform["size"]["grading"] is None
    assert graded["size"]["grading"] == {**{k: GRADED[k] for k in ("fine_rows", "transition_rows",
                                                                   "coarsest_spacing")},
                                         "bands_from_bottom": [[4, 4], [2, 2], [1, 12]]}
    assert graded["size"]["atoms"] < 0.6 * uniform["size"]["atoms"]
    P, P_graded = (r["result"]["pull_off_force"] for r in (uniform, graded))
    assert P > 5.0
    assert P_graded == pytest.approx(P, rel=3e-3)
    a, a_graded = (r["result"]["pull_off_contact_radius"] for r in (uniform, graded))
    assert abs(a_graded - a) <= 1.0
