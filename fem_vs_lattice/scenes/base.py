"""Scene descriptions: one set of named physical parameters, mapped onto either solver.

A scene lists its parameters (paper symbols, defaults = the paper's values, units) and, per
solver, a runner taking the resolved parameters and returning `(result, size)`: `result` holds the
scene's result keys and ``checks`` (what the run verified before calling it a result), `size` the
problem size ({"atoms": ...} or {"dofs": ...}) plus solver statistics. Parameters used by one
solver only (numerical settings) name that solver.

Three rules make every answer a result (issue of refusals):
* a value outside a parameter's range, or parameters that break a rule between them (the scene's
  ``rules``), stop `resolve` with a `SceneError` naming the rule, before any work;
* a runner whose run did not reach what its result needs raises `NoResult`, never returns a number;
* ``size`` gives the problem's size from the parameters alone (`estimate`), so a caller can say it
  before a long run and refuse one this machine cannot hold (`memory.fits`).
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

SOLVERS = ("lattice", "fem")


class SceneError(ValueError):
    """A scene, solver, parameter name or value that is not allowed; says what is."""


class NotImplementedForSolver(SceneError):
    pass


#: the exceptions by which a solver says it could not reach a state (not a bug): module -> names
SOLVER_FAILURES = {"fem.newton": ("SolverFailed",), "fem.wrinkle": ("PathStopped",),
                   "lattice.engine": ("LatticeError", "MinimizationFailed"),
                   "lattice.wrinkle": ("SurfaceSelfContact",)}


def solver_failures(loaded_only=False) -> tuple:
    """The exception classes of `SOLVER_FAILURES`. ``loaded_only``: only those of modules already
    imported (only a loaded module can have raised one), so that handling an error imports no
    solver."""
    import importlib

    return tuple(getattr(sys.modules[m] if loaded_only else importlib.import_module(m), name)
                 for m, names in SOLVER_FAILURES.items() if not loaded_only or m in sys.modules
                 for name in names)


class NoResult(RuntimeError):
    """A run that ended without what its result needs (no contact reached, a state that lost
    stability, a folded lattice): the message says what happened and what to change."""


@dataclass(frozen=True)
class Parameter:
    name: str
    default: object
    unit: str
    doc: str
    kind: type = float
    minimum: float | None = None  # exclusive lower bound
    choices: tuple | None = None
    solvers: tuple = SOLVERS  # which solvers read it

    def parse(self, text):
        try:
            value = self.kind(text) if not isinstance(text, self.kind) else text
        except (TypeError, ValueError):
            raise SceneError(f"parameter {self.name} must be {self.kind.__name__}, got {text!r}")
        if self.kind is float and not math.isfinite(value):
            raise SceneError(f"parameter {self.name} must be finite, got {text!r}")
        if self.minimum is not None and not value > self.minimum:
            raise SceneError(f"parameter {self.name} must be > {self.minimum} ({self.unit}), "
                             f"got {value}")
        if self.choices is not None and value not in self.choices:
            raise SceneError(f"parameter {self.name} must be one of {list(self.choices)}, "
                             f"got {value!r}")
        return value

    def describe(self):
        where = "" if self.solvers == SOLVERS else f" [{'/'.join(self.solvers)} only]"
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.name} = {self.default}{unit}: {self.doc}{where}"


@dataclass(frozen=True)
class Scene:
    name: str
    doc: str
    parameters: tuple
    result_keys: tuple
    runners: dict = field(default_factory=dict)  # solver -> Callable[[dict], (result, size)]
    #: (solver, params) -> None; raises SceneError (or ValueError) naming a broken rule between
    #: parameters
    rules: Callable | None = None
    #: (solver, params) -> {"atoms": n} or {"unknowns": n}: the problem's size before any work
    size: Callable | None = None
    #: does a run write artefacts (VTU, dumps) when asked to (`run --artefacts`)?
    writes_artefacts: bool = True

    def parameter(self, name) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise SceneError(f"scene {self.name} has no parameter {name!r}; allowed: "
                         + ", ".join(p.name for p in self.parameters))

    def overrides_for(self, solver, overrides) -> dict:
        """The subset of `overrides` that `solver` reads (for settings shared by a comparison)."""
        return {k: v for k, v in overrides.items() if solver in self.parameter(k).solvers}

    def resolve(self, solver, overrides=None) -> dict:
        """Defaults updated by `overrides` (name -> text or value), only the solver's own."""
        check_solver(solver)
        overrides = dict(overrides or {})
        for name in overrides:
            p = self.parameter(name)
            if solver not in p.solvers:
                raise SceneError(f"parameter {name} is read by the {'/'.join(p.solvers)} solver "
                                 f"only, not by {solver}")
        params = {p.name: p.parse(overrides.get(p.name, p.default))
                  for p in self.parameters if solver in p.solvers}
        if self.rules is not None:
            try:
                self.rules(solver, params)
            except SceneError:
                raise
            except ValueError as exc:   # a solver package's own check of the same rule
                raise SceneError(f"scene {self.name}/{solver}: {exc}") from None
        return params

    def estimate(self, solver, params) -> dict:
        """The problem's size from resolved parameters, before any work ({} if not known)."""
        return self.size(solver, params) if self.size is not None else {}

    def run(self, solver, overrides=None) -> dict:
        """Run one solver; returns the run record written by `run --json`."""
        params = self.resolve(solver, overrides)
        runner: Callable | None = self.runners.get(solver)
        if runner is None:
            raise NotImplementedForSolver(f"scene {self.name}: solver {solver} is not implemented yet")
        start, cpu = time.perf_counter(), time.process_time()
        result, size = runner(params)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        missing = [k for k in self.result_keys if k not in result]
        if missing:
            raise RuntimeError(f"scene {self.name}/{solver} did not produce {missing}")
        checks = result.pop("checks", [])
        return {"scene": self.name, "solver": solver, "params": params, "result": result,
                "checks": checks, "wall_time_s": wall, "cpu_time_s": cpu, "size": size}


def check_solver(solver):
    if solver not in SOLVERS:
        raise SceneError(f"solver must be one of {list(SOLVERS)}, got {solver!r}")


def parse_assignments(items) -> dict:
    """['KEY=VALUE', ...] -> {KEY: 'VALUE'}."""
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SceneError(f"--set expects KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out
