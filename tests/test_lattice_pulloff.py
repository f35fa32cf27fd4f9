"""Lattice pull-off (paper Sec. 5) on tiny periodic bilayers in LAMMPS: the flat reference obeys
JKR, a wrinkled surface detaches through force jumps, and the compressed state is cached."""
import numpy as np
import pytest

from fem_vs_lattice.physics.adhesion import lattice_adhesion_law
from fem_vs_lattice.physics.references import jkr_pull_off_force
from fem_vs_lattice.scenes.pulloff import measure_path
from fem_vs_lattice.physics.contact import contact_edge_gap
from fem_vs_lattice.paths.indentation import lattice_compression, lattice_pull_off

EPS, SIGMA, RC = 0.5, 1.5, 6.0
#: two wrinkles of the paper's bilayer (h = 2, Gf/Gs = 100) on a shallow cell
WRINKLED = dict(Gs=2.0, lam_s=40.0, Gf=200.0, lam_f=4000.0, h=2, L=84, H=20)


def test_flat_thin_film_pull_off_follows_jkr_eq5():
    # a one-row film only twice as stiff as the substrate: the body is the substrate (G = 2)
    out = lattice_pull_off(2.0, 40.0, 4.0, 80.0, 1, 46, 24, 20.0, EPS, SIGMA, RC, 0.0, max_depth=3.0,
                           force_tolerance=1e-5)
    gamma = lattice_adhesion_law(EPS, SIGMA, RC).gamma
    # measured +0.8 % at this size (lattice JKR on a block: +7 % at R = 200); the domain is tiny
    assert out["pull_off_force"] == pytest.approx(jkr_pull_off_force(2.0, 20.0, gamma), rel=0.05)
    assert out["compression_force_evaluations"] == 0
    # P > 0 compressive: the pull-in jump on approach pulls the indenter down
    pull_in = [j for j in out["jumps"] if j["phase"] == "approach"]
    assert pull_in and min(j["force_after"] - j["force_before"] for j in pull_in) < -5.0


def test_the_flat_cell_slides_to_no_lateral_force_and_its_pull_off_does_not_follow_the_bottom_row(monkeypatch):
    # the published set-up holds the bottom row in y only: the periodic solid slides, so no
    # equilibrium carries a lateral force, and nothing at the bottom can hold one. A bottom atom
    # held in x did (0.86 after pull-in) through its own compliance, and the pull-off followed the
    # bottom row's spacing: measured 19.276 uniform against 19.180 graded (-0.50 %); free,
    # 19.8158 against 19.8160
    from lattice.builders import Grading
    from lattice.pulloff import PulloffSession

    lateral, normal = [], []

    def contact_force(session):
        fx, fy = session.session.held_force(session.indenter_fix)
        lateral.append(abs(fx))
        normal.append(abs(fy))
        return float(fy)

    monkeypatch.setattr(PulloffSession, "contact_force", contact_force)
    flat = dict(WRINKLED, R=30.0, eps=EPS, sigma=SIGMA, rc=RC, strain=0.0, max_depth=4.5, force_tolerance=1e-4)
    uniform = lattice_pull_off(**flat)
    graded = lattice_pull_off(**flat, grading=Grading(12, 2, 4))
    assert max(normal) > 10.0 and max(lateral) < 1e-5 * max(normal)
    assert graded["atoms"] < 0.75 * uniform["atoms"]
    assert graded["pull_off_force"] == pytest.approx(uniform["pull_off_force"], rel=1e-4)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("pulloff-cache")


@pytest.fixture(scope="module")
def wrinkled(cache):
    # a dump is written along (the artefacts of `run --artefacts`); the start 2.5 above the crest is inside the pull-in range: the crest snaps into contact in
    # the first relaxation (the slow creep of the approach, CG near a fold, is skipped). Newton
    # (lattice.relax): the stiff film costs CG ~1e5 force evaluations per step
    return lattice_pull_off(**WRINKLED, R=30.0, eps=EPS, sigma=SIGMA, rc=RC, strain=0.08, initial_gap=2.5,
                            max_depth=2.0, cache_dir=cache, force_tolerance=1e-4, min_style="newton",
                            dump_path=str(cache / "wrinkled.dump"))


def test_dump_frames_are_the_path_states(wrinkled, cache):
    """One frame per snapshot (start, before/after each jump, deepest, pull-off), each with
    every atom, the last one the pull-off state."""
    text = (cache / "wrinkled.dump").read_text().split("\n")
    starts = [i for i, line in enumerate(text) if line.startswith("ITEM: TIMESTEP")]
    frames = wrinkled["snapshots"]
    assert len(starts) == len(frames) == 3 + 2 * len(wrinkled["jumps"])
    assert all(int(text[i + 3]) == wrinkled["atoms"] for i in starts)
    assert frames[0].endswith("#start") and frames[-1].endswith("#pull-off")
    assert any(f.endswith("#deepest") for f in frames)


def test_compressed_state_is_wrinkled_and_cached(wrinkled, cache):
    y = np.asarray(wrinkled["surfaces"][0]["y"])
    # two rows of film compressed 8 % (3.4 x the onset strain): amplitude of order h
    assert 0.5 * (y.max() - y.min()) > 1.5
    assert wrinkled["compression_force_evaluations"] > 0
    again, from_cache = lattice_compression(**WRINKLED, strain=0.08, cache_dir=cache)
    assert from_cache and not wrinkled["compression_from_cache"]
    assert again.box_length == pytest.approx(84 * 0.92)
    assert again.critical_strain == pytest.approx(wrinkled["critical_strain"])


def test_wrinkled_surface_detaches_through_a_jump(wrinkled):
    edge = contact_edge_gap(lattice_adhesion_law(EPS, SIGMA, RC))
    c = wrinkled["curve"]
    raw = dict(c, surfaces=wrinkled["surfaces"], centers=wrinkled["centers"], x_axis=wrinkled["x_axis"])
    m = measure_path(raw, 30.0, edge)
    # in contact from the start, on the crest under the indenter's axis
    (first,) = m["curve"]["contacts"][0]
    assert first[0] < wrinkled["x_axis"] < first[1]
    detach = [j for j in m["force_jumps"] if j["phase"] == "retraction" and j["detached"] is not None]
    assert detach and all(j["size"] > 0 for j in detach)   # losing contact loses tension
    assert abs(detach[-1]["detached_x"]) < 2.0 and detach[-1]["n_contacts_after"] == 0
    assert m["pull_off_force"] > 0
    assert m["pull_off_force"] == pytest.approx(wrinkled["pull_off_force"])


def _detachments(record):
    """(depth, contacts before, contacts after) of each retraction jump that loses a contact."""
    return [(j["depth"], j["n_contacts_before"], j["n_contacts_after"]) for j in record["result"]["force_jumps"]
            if j["phase"] == "retraction" and j["n_contacts_after"] < j["n_contacts_before"]]


@pytest.mark.slow
def test_the_cross_check_cell_lets_its_contacts_go_one_at_a_time_where_the_fem_does():
    """The eight-wrinkle cross-check (337 x 30, 10,718 atoms, the lattice's default depth steps):
    on retraction the crests let go one at a time, as in the FEM's committed run of the same
    scene (reports/data/pulloff-crosscheck.json), each at the FEM's depth within 0.15. A descent
    that passes the basin of one crest's state into the next lets two go at once (a stale shifted
    preconditioner, `lattice.newton_min.DESCENT_AGE`)."""
    import json
    from pathlib import Path

    from fem_vs_lattice.scenes.cases import CROSSCHECK
    from fem_vs_lattice.scenes.registry import get_scene

    fem = json.loads((Path(__file__).parents[1] / "reports" / "data" / "pulloff-crosscheck.json").read_text())["fem"]
    lattice = get_scene("pulloff").run("lattice", CROSSCHECK)
    found, expected = _detachments(lattice), _detachments(fem)
    assert [(b, a) for _, b, a in found] == [(b, a) for _, b, a in expected] == [(4, 3), (3, 2), (2, 1), (1, 0)]
    # measured: the lattice's depths -0.02 to +0.06 from the FEM's (3.053, 2.058, 1.124, 0.532
    # against 3.072, 1.997, 1.092, 0.492)
    assert all(abs(d - e) < 0.15 for (d, _, _), (e, _, _) in zip(found, expected))


def test_the_arc_s_refusal_names_the_cell_where_the_cell_and_not_arc_reach_caps_the_arc():
    from lattice.pulloff import arc_remedy, cell_arc
    # the 337 x 30 cross-check at strain 0.1 pressed to travel 10: R = 1000 in a cell 303.3 long
    box = 337 * 0.9
    reach, _ = cell_arc(1000.0, 6.0, 6.0, 10.0, box)
    assert arc_remedy(reach, 6.0, 6.0, 10.0, box) == ("the arc is as wide as the periodic cell of "
                                                      "length 303.3 allows: widen L or lower R")
    # the small cross-check's R = 30 in its 77-long cell: the arc is the one arc_reach asks for
    reach, _ = cell_arc(30.0, 6.0, 6.0, 8.0, 84 * 0.92)
    assert reach == 50.0
    assert arc_remedy(reach, 6.0, 6.0, 8.0, 84 * 0.92) == ("raise arc_reach above 50 (the height up "
                                                           "to which the indenter arc is kept)")


def test_the_paper_cell_keeps_the_published_arc_and_more_where_the_travel_needs_it():
    from lattice.indent import interacting_reach
    from lattice.pulloff import PUBLISHED_ARC_REACH, cell_arc
    box = 2032 * 0.9
    reach, arc = cell_arc(2000.0, 6.0, 6.0, 12.0, box)
    assert reach == PUBLISHED_ARC_REACH == 50.0
    # kept up to 50 above the lowest particle, spacing 1 along the circle: half-width
    # sqrt(2 R 50 - 50^2) = 444.4
    assert abs(arc[:, 1].max() - arc[:, 1].min() - 50.0) < 1.0
    assert abs(arc[:, 0].max() - arc[:, 0].min() - 2 * (2 * 2000.0 * 50 - 50**2) ** 0.5) < 2.0
    # a travel that needs more than 50 keeps what it needs
    deep = cell_arc(2000.0, 6.0, 6.0, 60.0, box)[0]
    assert deep == interacting_reach(6.0, 6.0, 60.0) > 50.0
    assert cell_arc(2000.0, 6.0, 6.0, 12.0, box, arc_reach=80.0)[0] == 80.0
