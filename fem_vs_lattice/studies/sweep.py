"""Sweeps: one scene and solver over a list of parameter points, each point a cached run
(`studies.runs.cached_run`), run in parallel processes through a `concurrent.futures` executor.

Any object with the Executor's `submit` whose futures `concurrent.futures.as_completed` accepts
will do, so a sweep that outgrows one machine runs unchanged on a Dask cluster:
`run_sweep(..., executor=distributed.Client(address).get_executor())` (optional extra `dask`).
The workers must see the same code and the same cache folder (`FEM_VS_LATTICE_RUNS`).

A point whose run fails is recorded with its error message; the others go on. Finished points
are in the cache as soon as they finish, so an interrupted sweep run again resumes from there.
"""
from __future__ import annotations

import concurrent.futures
import itertools
import multiprocessing
import sys

from fem_vs_lattice.studies.runs import cached_run
from fem_vs_lattice.mpi_launch import available_cores
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.scenes.base import SceneError


def grid(fixed, varied) -> list[dict]:
    """Every combination of the `varied` values ({name: [values]}, first name slowest), each
    on top of the `fixed` overrides."""
    names = list(varied)
    return [{**fixed, **dict(zip(names, values))}
            for values in itertools.product(*(varied[n] for n in names))]


def run_point(scene, solver, overrides) -> dict:
    """One point (in a worker process): its run record, or, if it failed, the point and the error.
    Never raises, so a failing point neither cancels the sweep nor loses its message."""
    try:
        record = cached_run(scene, solver, overrides)
    except Exception as exc:  # recorded, not swallowed: the sweep's output and exit code say so
        return {"scene": scene, "solver": solver, "overrides": dict(overrides),
                "error": f"{type(exc).__name__}: {exc}"}
    return {"overrides": dict(overrides), **record}


def points_from_cache(points) -> list[int]:
    """The indices of a sweep's points whose records came from the run cache (their provenance
    says so: `studies.runs.cached_run`)."""
    return [i for i, p in enumerate(points) if p.get("provenance", {}).get("from_cache")]


def print_progress(done, total, entry):
    status = f"failed: {entry['error']}" if "error" in entry else f"{entry['wall_time_s']:.1f} s"
    print(f"sweep: {done}/{total} {entry['overrides']} {status}", file=sys.stderr, flush=True)


def run_sweep(scene, solver, points, jobs=1, executor=None, progress=print_progress) -> dict:
    """Run every point (a dict of overrides) of `scene` with `solver`.

    jobs: worker processes of a local `ProcessPoolExecutor` (1: in this process), from 1 to the
    cores available; executor: run on this one instead (jobs is then ignored).
    Returns {"scene", "solver", "points": [record or failure, in the order of `points`],
    "failed": count}. Bad parameters are refused before anything runs.
    """
    points = [dict(p) for p in points]
    if not points:
        raise SceneError("a sweep needs at least one point")
    s = get_scene(scene)
    for i, p in enumerate(points):
        try:
            s.resolve(solver, p)
        except SceneError as exc:
            raise SceneError(f"sweep point {i} {p}: {exc}") from None
    results = [None] * len(points)
    done = 0

    def finished(i, entry):
        nonlocal done
        results[i] = entry
        done += 1
        if progress is not None:
            progress(done, len(points), entry)

    if executor is None and jobs == 1:
        for i, p in enumerate(points):
            finished(i, run_point(scene, solver, p))
    else:
        own = executor is None
        if own:
            cores = available_cores()
            if not isinstance(jobs, int) or not 1 <= jobs <= cores:
                raise SceneError(f"--jobs must be a whole number from 1 to {cores} (the cores "
                                 f"this process may use), got {jobs!r}")
            # spawned, not forked: a forked copy of a process that has MPI (LAMMPS) initialised
            # is not a process MPI knows how to run
            executor = concurrent.futures.ProcessPoolExecutor(
                jobs, mp_context=multiprocessing.get_context("spawn"))
        try:
            futures = {executor.submit(run_point, scene, solver, p): i for i, p in enumerate(points)}
            for future in concurrent.futures.as_completed(futures):
                i = futures[future]
                try:
                    entry = future.result()
                except Exception as exc:  # the worker itself died (e.g. killed, out of memory)
                    entry = {"scene": scene, "solver": solver, "overrides": points[i],
                             "error": f"worker failed: {type(exc).__name__}: {exc}"}
                finished(i, entry)
        finally:
            if own:
                executor.shutdown(wait=True, cancel_futures=True)
    return {"scene": scene, "solver": solver, "points": results,
            "failed": sum("error" in r for r in results)}
