"""Every test runs against an empty run cache of its own: `run` keeps its records there, and a
record left by another test (or by a user's runs) must never stand in for a computation."""
import pytest


@pytest.fixture(autouse=True)
def _own_run_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FEM_VS_LATTICE_RUNS", str(tmp_path / "run-cache"))
