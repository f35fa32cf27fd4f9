"""Scene descriptions: one set of named physical parameters, mapped onto either solver.

A scene lists its parameters (paper symbols, defaults = the paper's values, units) and, per
solver, a runner taking the resolved parameters and returning `(result, size)`: `result` holds the
scene's result keys, `size` the problem size ({"atoms": ...} or {"dofs": ...}) plus solver
statistics. Parameters used by one solver only (numerical settings) name that solver.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

SOLVERS = ("lattice", "fem")


class SceneError(ValueError):
    """A scene, solver, parameter name or value that is not allowed; says what is."""


class NotImplementedForSolver(SceneError):
    pass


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
        return {p.name: p.parse(overrides.get(p.name, p.default))
                for p in self.parameters if solver in p.solvers}

    def run(self, solver, overrides=None) -> dict:
        """Run one solver; returns the run record written by `run --json`."""
        params = self.resolve(solver, overrides)
        runner: Callable | None = self.runners.get(solver)
        if runner is None:
            raise NotImplementedForSolver(f"scene {self.name}: solver {solver} is not implemented yet")
        start = time.perf_counter()
        result, size = runner(params)
        wall = time.perf_counter() - start
        missing = [k for k in self.result_keys if k not in result]
        if missing:
            raise RuntimeError(f"scene {self.name}/{solver} did not produce {missing}")
        return {"scene": self.name, "solver": solver, "params": params, "result": result,
                "wall_time_s": wall, "size": size}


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
