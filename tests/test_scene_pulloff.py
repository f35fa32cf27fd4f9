"""Scene `pulloff`: parameter checks, the shared contact segments and the jump bookkeeping."""
import numpy as np
import pytest

from fem_vs_lattice.physics.contact import contact_segments
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.scenes.pulloff import describe_jumps
from fem_vs_lattice.scenes.base import SceneError


@pytest.mark.parametrize("solver", ["lattice", "fem"])
@pytest.mark.parametrize("overrides, message", [
    ({"h": 40, "H": 30}, "film thickness h = 40 must be smaller than the body height H = 30"),
    ({"Gf": -200.0}, "parameter Gf must be > 0"),
    ({"Gs": 0.0}, "parameter Gs must be > 0"),
    ({"strain": 0.6}, "strain must be in [0, 0.5)"),
    ({"strain": -0.1}, "strain must be in [0, 0.5)"),
    ({"sigma": 7.0}, "cutoff rc = 6.0 must exceed sigma = 7.0"),
])
def test_bad_parameters_are_refused_before_any_work(solver, overrides, message):
    with pytest.raises(SceneError, match=message.replace("[", r"\[").replace(")", r"\)")):
        get_scene("pulloff").run(solver, overrides)


def test_defaults_are_the_papers_section_5_2():
    p = get_scene("pulloff").resolve("fem")
    assert (p["Gs"], p["Gf"], p["h"], p["L"], p["H"], p["R"], p["eps"], p["sigma"], p["rc"],
            p["strain"]) == (2.0, 200.0, 4, 2022, 1000, 2000.0, 0.1, 1.5, 6.0, 0.1)


def test_contact_segments_of_a_wavy_gap_are_its_runs_below_the_edge():
    # gap 2 + cos x below 1.5 where cos x < -0.5: |x - pi (2k+1)| < pi/3, ends exact to O(dx^2)
    x = np.linspace(-10, 10, 2001)
    segments = contact_segments(x[::-1], (2 + np.cos(x))[::-1], 1.5)   # order does not matter
    expected = [[-10.0, -3 * np.pi + np.pi / 3], [-np.pi - np.pi / 3, -np.pi + np.pi / 3],
                [np.pi - np.pi / 3, np.pi + np.pi / 3], [3 * np.pi - np.pi / 3, 10.0]]
    assert np.allclose(segments, expected, atol=1e-5)
    assert contact_segments(x, 2 + np.cos(x) + 5, 1.5) == []
    assert contact_segments(x, 2 + np.cos(x) - 5, 1.5) == [[-10.0, 10.0]]


def test_a_jump_that_loses_a_contact_names_the_wrinkle_that_detached():
    curve = {"depth": [3.0, 2.9, 2.8], "force": [-10.0, -12.0, -4.0],
             "phase": ["retraction"] * 3, "jump": [False, False, True]}
    contacts = [[[-50, -40], [-5, 5], [40, 50]], [[-49, -41], [-4, 4], [41, 49]],
                [[-3, 3], [42, 48]]]
    (j,) = describe_jumps(curve, contacts, x_axis=0.0)
    assert (j["detached"], j["detached_x"], j["attached"]) == (0, -45.0, None)
    assert j["size"] == pytest.approx(8.0)
    assert (j["n_contacts_before"], j["n_contacts_after"], j["depth"]) == (3, 2, 2.8)


def test_the_lattice_minimiser_is_a_choice_newton_by_default():
    assert get_scene("pulloff").resolve("lattice")["min_style"] == "newton"
    with pytest.raises(SceneError, match=r"min_style must be one of \['newton', 'cg'\]"):
        get_scene("pulloff").run("lattice", {"min_style": "fire"})


def test_the_flat_path_is_computed_once_for_every_strain_of_a_sweep(tmp_path, monkeypatch):
    from fem_vs_lattice.scenes import pulloff as scene_pulloff

    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(tmp_path))
    calls = []

    def compute(tag):
        def run():
            calls.append(tag)
            return {"force": np.array([0.0, -1.5]), "jump": [np.bool_(False), True]}, {"atoms": 7}
        return run

    for strain in (0.05, 0.1):
        p = get_scene("pulloff").resolve("lattice", {"strain": strain})
        run, size = scene_pulloff._cached_path("lattice", p, "flat", 0.0, compute("flat"))
        assert run == {"force": [0.0, -1.5], "jump": [False, True]}  # plain JSON values
        wrinkled = scene_pulloff._cached_path("lattice", p, "wrinkled", strain, compute(strain))
        assert wrinkled[0]["force"] == [0.0, -1.5]
    assert calls == ["flat", 0.05, 0.1]   # the second point's flat path came from the cache
    assert size == {"atoms": 7, "path_from_cache": True}
    p = get_scene("pulloff").resolve("lattice", {"strain": 0.1, "eps": 0.25})  # another flat path
    scene_pulloff._cached_path("lattice", p, "flat", 0.0, compute("flat eps 0.25"))
    assert calls[-1] == "flat eps 0.25"


def _fem_cell_arguments(monkeypatch, name, runs):
    """The argument ``name`` the FEM pull-off passes to the wrinkled cell for each (parameters,
    keywords of `run_fem`) of ``runs``, each run stopped there."""
    from fem import pulloff
    from fem_vs_lattice.scenes import pulloff as scene_pulloff

    seen = []

    def stop(*args, **kwargs):
        seen.append(kwargs[name])
        raise RuntimeError("stop here")

    monkeypatch.setattr(pulloff, "wrinkled_indentation", stop)
    monkeypatch.setattr(scene_pulloff, "_cached_path", lambda solver, p, n, strain, compute, settings=None: compute())
    for p, keywords in runs:
        with pytest.raises(RuntimeError, match="stop here"):
            scene_pulloff.run_fem(p, **keywords)
    return seen


def test_the_fem_cell_mesh_is_a_scene_parameter_checked_before_any_work(monkeypatch):

    with pytest.raises(ValueError, match="cells_per_wavelength must be an even integer >= 4, got 15"):
        get_scene("pulloff").run("fem", {"cells_per_wavelength": 15})
    with pytest.raises(SceneError, match="read by the fem solver only"):
        get_scene("pulloff").run("lattice", {"cells_per_wavelength": 16})
    p = get_scene("pulloff").resolve("fem")
    meshes = _fem_cell_arguments(monkeypatch, "wrinkle_mesh", [
        (p, {}), (p, {"wrinkle_mesh": {"cells_per_wavelength": 12, "film_layers": 3}})])
    # the paper-size default, then a ladder rung's mesh over it
    assert meshes == [{"cells_per_wavelength": 16}, {"cells_per_wavelength": 12, "film_layers": 3}]


def test_the_fem_seed_s_wave_count_is_eq3_s_unless_given(monkeypatch):
    with pytest.raises(SceneError, match="n_waves must be > -1"):
        get_scene("pulloff").run("fem", {"n_waves": -2})
    with pytest.raises(SceneError, match="read by the fem solver only"):
        get_scene("pulloff").run("lattice", {"n_waves": 24})
    seeds = _fem_cell_arguments(monkeypatch, "n_waves", [
        (get_scene("pulloff").resolve("fem", {"L": 2032, "n_waves": n}), {}) for n in (0, 24)])
    assert seeds == [25, 24]   # 2032 / 80.9 (Eq. 3) rounds to 25


def test_the_published_protocol_starts_108_above_the_flat_surface_less_the_crest_s_rise():
    from fem_vs_lattice.scenes.pulloff import PUBLISHED, protocol, published_start_gap
    from fem_vs_lattice.scenes.base import NoResult

    assert published_start_gap(100.0) == pytest.approx(8.0)
    p = get_scene("pulloff").resolve("fem", {"protocol": "published"})
    assert protocol(p, lambda: 101.5) == (pytest.approx(6.5), 15.0, -12.5, 0.0)
    assert PUBLISHED["travel"] - PUBLISHED["retraction"] == -12.5
    # a published start inside the adhesion's reach (rc = 6): the path starts rc above the crest
    # and approaches it first, then the published travel and retraction follow
    start, deepest, back, lead = protocol(p, lambda: 106.0)
    assert (start, lead) == (p["rc"], pytest.approx(4.0))
    assert (deepest, back) == (pytest.approx(19.0), pytest.approx(-8.5))
    # the default protocol takes the parameters' own and never asks for the crest
    q = get_scene("pulloff").resolve("fem", {"initial_gap": 4.0, "max_depth": 9.0})
    assert protocol(q, lambda: 1 / 0) == (4.0, 9.0, None, None)
    with pytest.raises(NoResult, match="starts the indenter -2 above the highest crest"):
        protocol(p, lambda: 110.0)


def test_the_flat_reference_retracts_past_its_pull_off_under_either_protocol():
    """The published history ends the wrinkled path's retraction at 15 - 27.5 from its start; the
    flat reference, whose pull-off the preload does not change, is retracted until it lets go."""
    from fem_vs_lattice.scenes.pulloff import protocol, retraction_end

    published = protocol(get_scene("pulloff").resolve("fem", {"protocol": "published"}), lambda: 101.5)
    assert retraction_end(published, "wrinkled") == -12.5 and retraction_end(published, "flat") is None
    default = protocol(get_scene("pulloff").resolve("fem"), lambda: 1 / 0)
    assert retraction_end(default, "wrinkled") is None and retraction_end(default, "flat") is None


def test_the_protocol_record_states_the_published_start_and_where_the_path_began():
    from fem_vs_lattice.scenes.pulloff import protocol, protocol_record

    p = get_scene("pulloff").resolve("fem", {"protocol": "published"})
    start, deepest, _, lead = protocol(p, lambda: 106.0)        # published gap 2 < rc = 6
    wrinkled = {"curve": {"force": [0.0, -3.0, 12.5, -1.0],
                          "contacts": [[], [(9.0, 11.0)], [(4.0, 7.0), (9.0, 16.0)], []]}}
    stated = protocol_record(p, start, deepest, lead, wrinkled)
    assert stated["start_gap"] == pytest.approx(2.0)             # the published input's
    assert stated["path_start_gap"] == pytest.approx(6.0)        # where the approach began
    assert stated["published_start_depth"] == pytest.approx(4.0)
    assert stated["deepest_below_crest"] == pytest.approx(13.0)  # 15 of travel from 2 above
    assert stated["largest_compressive_force"] == 12.5
    assert stated["largest_contact_half_width"] == pytest.approx(6.0)
    q = get_scene("pulloff").resolve("fem")
    plain = protocol_record(q, *protocol(q, lambda: 1 / 0)[:2], None, wrinkled)
    assert plain["start_gap"] == 6.0 and plain["deepest_below_crest"] == 6.0 and "path_start_gap" not in plain


@pytest.mark.parametrize("protocol, hint", [("published", "the published protocol retracts 27.5 only"),
                                            ("default", None)])
def test_a_path_whose_retraction_ends_still_attached_has_no_pull_off(monkeypatch, protocol, hint):
    import fem_vs_lattice.scenes.pulloff as sp
    from fem_vs_lattice.scenes.base import NoResult

    def measured(n_contacts):
        # the most tensile force is the last point's, and the indenter holds on there
        curve = {"depth": [1.0, 0.0, -1.0], "force": [5.0, -40.0, -63.0], "n_contacts": [1, 3, n_contacts]}
        return {"max_contacts": 3, "curve": curve, "pull_off_force": 63.0}
    paths = iter([measured(0), measured(2)])            # the wrinkled path let go, the flat one not
    monkeypatch.setattr(sp, "measure_path", lambda raw, R, edge: next(paths))
    p = {"eps": 1.0, "sigma": 1.5, "rc": 6.0, "R": 2000.0, "max_depth": 12.0, "protocol": protocol}
    with pytest.raises(NoResult, match="the flat path's retraction ended at depth -1 with the indenter still "
                                       r"attached \(2 contact segments, force -63\): no pull-off") as refused:
        sp._summarise(p, None, None, (6.0, 12.0, None, None))
    assert (hint in str(refused.value)) if hint else "published" not in str(refused.value)
