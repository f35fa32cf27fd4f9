"""The cache store: one root for every result cache (`FEM_VS_LATTICE_RUNS`), nothing unpickled,
and an unreadable entry of each kind named on stderr and recomputed to the value a fresh
computation gives."""
import json
import math
import os
import pickle
import shutil

import numpy as np
import pytest

from fem.files import Unreadable, read_npz, write_npz
from fem.newton import State
from fem.pulloff import wrinkled_state
from fem_vs_lattice import store
from fem_vs_lattice.scenes import pulloff as scene_pulloff
from fem_vs_lattice.studies import runs
from fem_vs_lattice.paths import checkpoint
from fem_vs_lattice.paths.indentation import lattice_compression
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.results import read_json

#: a homogeneous periodic FEM cell (3,657 unknowns) and a lattice bilayer of 440 atoms
#: compressed below its onset (0.032): each about a second, and repeatable to the last bit
FEM_CELL = (2.0, 40.0, 2.0, 40.0, 2.0, 100.0, 50.0)
LATTICE_CELL = (2.0, 40.0, 200.0, 4000.0, 2, 40, 10)
LATTICE_STRAIN = 0.005


class _Marker:
    """Unpickling this creates the file ``path``: proof that something was unpickled."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def _damage(file, how, tmp_path):
    """Spoil ``file``: cut short, empty, garbage, a pickle or an archive holding a pickled
    array (whose loading would leave a marker file), a plain .npy, or an archive without the
    expected members."""
    data = open(file, "rb").read()
    blobs = {"truncated": data[: len(data) // 2], "empty": b"", "garbage": b"not an archive\n" * 20,
             "pickle": pickle.dumps({"arrays": _Marker(str(tmp_path / "unpickled"))})}
    if how in blobs:
        open(file, "wb").write(blobs[how])
    elif how == "npy":
        with open(file, "wb") as fh:
            np.save(fh, np.arange(3.0))
    elif how == "object array":          # a zip whose member is pickled (numpy's own writer)
        with open(file, "wb") as fh:
            np.savez(fh, a=np.array([_Marker(str(tmp_path / "unpickled"))], dtype=object), b="text")
    else:
        assert how == "other keys"
        write_npz(file, something=np.arange(3.0))


DAMAGES = ["truncated", "empty", "garbage", "pickle", "object array", "npy", "other keys"]


@pytest.mark.parametrize("how, reason", [("truncated", "BadZipFile"), ("empty", "not an .npz archive: empty file"),
                                         ("garbage", "not an .npz archive"), ("pickle", "not an .npz archive"),
                                         ("object array", "Object arrays cannot be loaded"),
                                         ("npy", "not an .npz archive"), ("other keys", "no a, b")])
def test_read_npz_names_why_a_file_is_unreadable_and_never_unpickles(tmp_path, how, reason):
    file = tmp_path / "x.npz"
    write_npz(file, a=np.arange(4.0), b="text")
    assert read_npz(file, ("a", "b"))["a"].tolist() == [0.0, 1.0, 2.0, 3.0]
    _damage(file, how, tmp_path)
    with pytest.raises(Unreadable, match=reason):
        read_npz(file, ("a", "b"))
    assert not (tmp_path / "unpickled").exists()


def test_object_arrays_are_refused_rather_than_pickled(tmp_path):
    with pytest.raises(TypeError, match="holds Python objects"):
        write_npz(tmp_path / "x.npz", a=np.array([{"k": 1}], dtype=object))
    assert not (tmp_path / "x.npz").exists()


def test_one_variable_moves_every_cache(tmp_path, monkeypatch):
    """`FEM_VS_LATTICE_RUNS`: run records directly in it, the pulloff paths (and checkpoints) and
    both solvers' compressed cells in its subfolders, as the scene hands them to the solvers."""
    root = tmp_path / "shared"
    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(root))
    assert store.root() == str(root) and store.folder(store.FEM_CELLS) == str(root / "pulloff-fem-cells")
    record = runs.cached_run("uniaxial", "fem", {"stretch": 1.1})
    assert [p.name for p in root.glob("uniaxial-fem-*.json")] != [] and record["params"]["stretch"] == 1.1

    class Stop(Exception):
        pass

    seen = {}

    def fem_stop(*args, cache_dir, checkpoint, **kwargs):
        seen["fem"] = (cache_dir, checkpoint)
        wrinkled_state(*FEM_CELL, 0.0, n_waves=2, cache_dir=cache_dir)   # a small cell in that cache
        raise Stop

    def lattice_stop(*args, cache_dir, **kwargs):
        seen["lattice"] = cache_dir
        lattice_compression(*LATTICE_CELL, LATTICE_STRAIN, cache_dir=cache_dir)
        raise Stop

    monkeypatch.setattr(scene_pulloff, "fem_pull_off", fem_stop)
    monkeypatch.setattr(scene_pulloff, "lattice_pull_off", lattice_stop)
    with pytest.raises(Stop):
        scene_pulloff.run_fem(get_scene("pulloff").resolve("fem"))
    with pytest.raises(Stop):
        scene_pulloff._run_lattice(get_scene("pulloff").resolve("lattice"))
    fem_cells, path_checkpoint = seen["fem"]
    assert fem_cells == str(root / "pulloff-fem-cells") and seen["lattice"] == str(root / "pulloff-lattice-cells")
    assert os.path.dirname(path_checkpoint) == str(root / "pulloff-paths") and path_checkpoint.endswith(".checkpoint")
    assert len(list((root / "pulloff-fem-cells").glob("wrinkled-*.npz"))) == 1
    assert len(list((root / "pulloff-lattice-cells").glob("bilayer-*.npz"))) == 1
    p = get_scene("pulloff").resolve("fem")
    assert os.path.dirname(scene_pulloff._path_file("fem", p, "flat", 0.0)) == str(root / "pulloff-paths")


@pytest.mark.parametrize("content", ['{"scene": "uniax', "\x00\xff garbage", '["a list"]',
                                     '{"scene": "uniaxial", "result": {}}'])
def test_an_unreadable_run_record_is_named_and_recomputed(tmp_path, monkeypatch, capfd, content):
    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(tmp_path))
    fresh = runs.cached_run("uniaxial", "fem", {"stretch": 1.1})
    (path,) = tmp_path.glob("uniaxial-fem-*.json")
    path.write_text(content)
    capfd.readouterr()
    again = runs.cached_run("uniaxial", "fem", {"stretch": 1.1})
    err = capfd.readouterr().err
    assert f"cache entry {path} unreadable (" in err and err.endswith(": recomputing\n")
    assert again["result"] == fresh["result"] and read_json(path)["result"] == fresh["result"]
    runs.cached_run("uniaxial", "fem", {"stretch": 1.1})
    assert capfd.readouterr().err == ""                      # replaced by a whole record


def test_an_unreadable_path_record_is_named_and_recomputed(tmp_path, monkeypatch, capfd):
    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(tmp_path))
    p = get_scene("pulloff").resolve("lattice", {"strain": 0.05})
    calls = []

    def compute():
        calls.append(1)
        return {"force": [0.0, -1.5]}, {"atoms": 7}

    scene_pulloff._cached_path("lattice", p, "flat", 0.0, compute)
    (file,) = (tmp_path / "pulloff-paths").glob("lattice-flat-*.json")
    file.write_text('{"solver": "lattice", "par')
    capfd.readouterr()
    run, size = scene_pulloff._cached_path("lattice", p, "flat", 0.0, compute)
    assert f"cache entry {file} unreadable (JSONDecodeError" in capfd.readouterr().err
    assert calls == [1, 1] and run == {"force": [0.0, -1.5]} and size == {"atoms": 7, "path_from_cache": False}


@pytest.fixture(scope="module")
def fem_cell(tmp_path_factory):
    """A fresh FEM cell at strain 0 and the cache file it left."""
    folder = tmp_path_factory.mktemp("fem-cells")
    cell = wrinkled_state(*FEM_CELL, 0.0, n_waves=2, cache_dir=folder)
    return cell, folder


@pytest.mark.parametrize("how", DAMAGES + ["other parameters", "other size"])
def test_an_unreadable_fem_cell_is_named_and_recomputed(fem_cell, tmp_path, capfd, how):
    fresh, original = fem_cell
    folder = tmp_path / "cells"
    shutil.copytree(original, folder)
    file = folder / os.path.basename(fresh.info["cache_file"])
    if how == "other parameters":        # a whole cell of another seed under this one's name
        other = wrinkled_state(*FEM_CELL, 0.0, n_waves=2, seed_amplitude=2e-3, cache_dir=tmp_path / "other")
        shutil.copy(other.info["cache_file"], file)
    elif how == "other size":            # these parameters, but a state of another length
        arrays = read_npz(file)
        write_npz(file, **dict(arrays, u=arrays["u"][:-2]))
    else:
        _damage(file, how, tmp_path)
    capfd.readouterr()
    again = wrinkled_state(*FEM_CELL, 0.0, n_waves=2, cache_dir=folder)
    err = capfd.readouterr().err
    assert err.startswith(f"cache entry {file} unreadable (") and err.endswith("): recomputing\n")
    assert not again.info["from_cache"] and np.array_equal(again.state.u, fresh.state.u)
    assert not (tmp_path / "unpickled").exists()
    replaced = wrinkled_state(*FEM_CELL, 0.0, n_waves=2, cache_dir=folder)
    assert replaced.info["from_cache"] and np.array_equal(replaced.state.u, fresh.state.u)


def test_a_compression_passes_over_an_unreadable_cell_on_its_way(tmp_path, capfd):
    """Strain 0.02 with the cell at 0.02 gone and the one at 0.01 damaged: named, and the path
    runs from strain 0 to the state a path without a cache reaches."""
    first = wrinkled_state(*FEM_CELL, 0.02, n_waves=2, cache_dir=tmp_path)
    files = sorted(tmp_path.glob("wrinkled-*.npz"), key=os.path.getmtime)
    os.remove(files[1])
    files[0].write_bytes(b"garbage")
    capfd.readouterr()
    again = wrinkled_state(*FEM_CELL, 0.02, n_waves=2, cache_dir=tmp_path)
    assert f"cache entry {files[0]} unreadable (" in capfd.readouterr().err
    assert again.info["continued_from"] == [] and np.array_equal(again.state.u, first.state.u)


def test_a_cached_cell_of_another_imperfection_on_the_way_is_named_and_the_path_starts_at_zero(tmp_path, capfd):
    """A cell at 0.01 whose mesh passes the file's checks but is not the one the path builds
    (vertices moved by 1e-6): the path does not go on from it."""
    first = wrinkled_state(*FEM_CELL, 0.02, n_waves=2, cache_dir=tmp_path)
    at_001, at_002 = sorted(tmp_path.glob("wrinkled-*.npz"), key=os.path.getmtime)
    os.remove(at_002)
    arrays = read_npz(at_001)
    write_npz(at_001, **dict(arrays, vertices=arrays["vertices"] + 1e-6))
    capfd.readouterr()
    again = wrinkled_state(*FEM_CELL, 0.02, n_waves=2, cache_dir=tmp_path)
    err = capfd.readouterr().err
    assert f"cache entry {at_001} unreadable (another imperfect cell" in err and "recomputing from strain 0" in err
    assert again.info["continued_from"] == [] and np.array_equal(again.state.u, first.state.u)


@pytest.fixture(scope="module")
def lattice_cell(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lattice-cells")
    cell, from_cache = lattice_compression(*LATTICE_CELL, LATTICE_STRAIN, cache_dir=folder)
    assert not from_cache
    (file,) = folder.glob("bilayer-*.npz")
    return cell, file


@pytest.mark.parametrize("how", DAMAGES + ["other parameters", "other size"])
def test_an_unreadable_lattice_cell_is_named_and_recomputed(lattice_cell, tmp_path, capfd, how):
    fresh, original = lattice_cell
    file = tmp_path / original.name
    shutil.copy(original, file)
    arrays = read_npz(file)
    if how == "other parameters":
        write_npz(file, **dict(arrays, params=json.dumps(dict(json.loads(str(arrays["params"])), strain=0.01))))
    elif how == "other size":
        write_npz(file, **dict(arrays, positions=arrays["positions"][:-1]))
    else:
        _damage(file, how, tmp_path)
    capfd.readouterr()
    again, from_cache = lattice_compression(*LATTICE_CELL, LATTICE_STRAIN, cache_dir=tmp_path)
    err = capfd.readouterr().err
    assert f"cache entry {file} unreadable (" in err and "): recomputing" in err
    assert not from_cache and np.array_equal(again.positions, fresh.positions)
    assert (again.box_length, again.critical_strain) == (fresh.box_length, fresh.critical_strain)
    assert not (tmp_path / "unpickled").exists()
    assert lattice_compression(*LATTICE_CELL, LATTICE_STRAIN, cache_dir=tmp_path)[1]     # replaced


def test_a_checkpoint_tree_comes_back_equal_and_only_the_named_types_are_built(tmp_path):
    state = State(0.5, np.arange(6.0), np.array([], dtype=float))
    tree = {"state": state, "pair": (1, "a", None), "inf": math.inf, "flags": [True, np.bool_(False)],
            "n": np.int64(3), "x": np.float64(0.1), "grid": np.eye(2), "nested": {"s": "t", "l": [1.5]}}
    file = tmp_path / "tree.checkpoint"
    checkpoint.save(file, tree)
    back = checkpoint.load(file, [State])
    assert isinstance(back["state"], State) and back["state"].t == 0.5
    assert np.array_equal(back["state"].u, state.u) and back["state"].p.shape == (0,)
    assert back["pair"] == (1, "a", None) and back["inf"] == math.inf and back["flags"] == [True, False]
    assert back["n"] == 3 and back["x"] == 0.1 and np.array_equal(back["grid"], np.eye(2))
    assert back["nested"] == {"s": "t", "l": [1.5]}
    with pytest.raises(Unreadable, match="an object of type 'fem.newton.State'"):
        checkpoint.load(file, [])                      # a type the reader did not name
    write_npz(file, tree=json.dumps({"format": checkpoint.FORMAT + 1, "tree": None}))
    with pytest.raises(Unreadable, match="format"):
        checkpoint.load(file, [State])
