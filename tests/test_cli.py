"""The command line: run records, artefact folders, sweeps and their exit codes, bad input."""
import json
import os
from dataclasses import replace
from datetime import datetime, timedelta

import pytest

from fem_vs_lattice import artefacts, store
from fem_vs_lattice.cli import SWEEP_POINT_FAILED, main
from fem_vs_lattice.physics.references import uniaxial_plane_strain
from fem_vs_lattice.scenes.registry import SCENES, get_scene
from fem_vs_lattice.results import read_json


@pytest.fixture
def runs(tmp_path, monkeypatch):
    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(tmp_path / "runs"))


def test_run_writes_the_record_of_the_patch_test(tmp_path, capsys):
    out = tmp_path / "u.json"
    assert main(["run", "uniaxial", "--solver", "fem", "--set", "stretch=0.8", "--json", str(out)]) == 0
    record = read_json(out)
    assert json.loads(capsys.readouterr().out) == record
    assert record["mpi_ranks"] == 1 and record["params"]["stretch"] == 0.8
    exact = uniaxial_plane_strain(2.0, 40.0, 0.8)
    assert record["result"]["lateral_stretch"] == pytest.approx(exact["lateral_stretch"], rel=1e-8)


def test_a_run_record_carries_its_provenance(tmp_path, capsys):
    out = tmp_path / "u.json"
    argv = ["run", "uniaxial", "--solver", "fem", "--set", "stretch=0.8", "--json", str(out)]
    assert main(argv) == 0
    block = read_json(out)["provenance"]
    assert block["command"] == f"fem-vs-lattice run uniaxial --solver fem --set stretch=0.8 --json {out}"
    assert block["code_version"]["fem"] == store.code_version("fem") == read_json(out)["code_version"]
    assert block["code_version"]["lattice"] == store.code_version("lattice")
    assert block["from_cache"] is False and block["machine"]["cores"] == os.cpu_count()
    assert len(block["machine"]["load_start"]) == len(block["machine"]["load_end"]) == 3
    assert datetime.fromisoformat(block["date_utc"]).utcoffset() == timedelta(0)
    # the same command again: the record from the run cache, with the block it was made with
    assert main(argv) == 0
    again = read_json(out)["provenance"]
    assert again["from_cache"] is True and again["computed"] == block
    capsys.readouterr()


def test_artefacts_folder_reaches_the_runner_and_only_during_the_run(tmp_path, monkeypatch):
    seen = []
    scene = get_scene("uniaxial")

    def runner(p):
        seen.append(artefacts.path("uniaxial-fem.vtu"))
        return scene.runners["fem"](p)

    # a scene that writes artefacts (uniaxial itself refuses --artefacts: it writes none)
    monkeypatch.setitem(SCENES, "uniaxial", replace(scene, writes_artefacts=True, runners={"fem": runner}))
    monkeypatch.setattr(artefacts, "DEFAULT_ROOT", str(tmp_path / "default"))
    main(["run", "uniaxial", "--solver", "fem", "--artefacts", str(tmp_path / "vtu")])
    main(["run", "uniaxial", "--solver", "fem"])           # from the run cache: no run
    main(["run", "uniaxial", "--solver", "fem", "--refresh"])
    main(["run", "uniaxial", "--solver", "fem", "--artefacts"])
    assert seen == [str(tmp_path / "vtu" / "uniaxial-fem.vtu"), None,
                    str(tmp_path / "default" / "uniaxial-fem" / "uniaxial-fem.vtu")]
    assert (tmp_path / "vtu").is_dir() and artefacts.path("x.vtu") is None and artefacts.folder() is None
    with artefacts.writing_to(tmp_path), pytest.raises(ValueError, match="plain file name"):
        artefacts.path("../x.vtu")


def test_sweep_writes_every_point_and_its_exit_code_tells_a_failure(tmp_path, runs, monkeypatch, capsys):
    original = get_scene("uniaxial").runners["fem"]

    def runner(p):
        if p["lam"] == 400.0:
            raise RuntimeError("Newton stalled (test)")
        return original(p)

    monkeypatch.setitem(get_scene("uniaxial").runners, "fem", runner)
    out = tmp_path / "sweep.json"
    code = main(["sweep", "uniaxial", "--solver", "fem", "--set", "L=4", "--vary", "stretch=1.1,0.9",
                 "--vary", "lam=40,400", "--json", str(out)])
    assert code == SWEEP_POINT_FAILED
    data = read_json(out)
    assert data["command"] == (f"fem-vs-lattice sweep uniaxial --solver fem --set L=4 --vary stretch=1.1,0.9 "
                               f"--vary lam=40,400 --json {out}")   # the file says how to remake it
    assert data["provenance"]["command"] == data["command"] and data["provenance"]["from_cache"] == []
    points = data["points"]
    assert [p["overrides"] for p in points] == [
        {"L": "4", "stretch": s, "lam": lam} for s in ("1.1", "0.9") for lam in ("40", "400")]
    for p in points:
        if p["overrides"]["lam"] == "400":
            assert p["error"] == "RuntimeError: Newton stalled (test)"
        else:
            exact = uniaxial_plane_strain(2.0, 40.0, p["params"]["stretch"])
            assert p["result"]["nominal_stress"] == pytest.approx(exact["nominal_stress"], rel=1e-8)
    assert "2 of 4 sweep points failed" in capsys.readouterr().err
    monkeypatch.setitem(get_scene("uniaxial").runners, "fem", original)
    assert main(["sweep", "uniaxial", "--solver", "fem", "--vary", "stretch=1.1"]) == 0


@pytest.mark.parametrize("argv, message", [
    (["run", "uniaxial", "--np", "0"], "--np must be a whole number of MPI ranks from 1 to"),
    (["run", "uniaxial", "--np", "2", "--solver", "fem"], "only --solver lattice"),
    (["run", "uniaxial", "--np", "2", "--set", "stretch=-1"], "stretch must be > 0"),
    (["sweep", "uniaxial", "--vary", "stretch"], "--vary expects KEY=V1,V2"),
    (["sweep", "uniaxial", "--vary", "stretch=1.1", "--jobs", "99"], "--jobs must be a whole number"),
])
def test_bad_input_says_what_is_allowed(argv, message, runs, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err
