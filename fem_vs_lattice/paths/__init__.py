"""Path following for every scene and both solvers: one continuation driver
(:mod:`.continuation`) over a small solver interface (:mod:`.equilibrium`), with what is read
off a path in one place (:mod:`.measures`)."""
from fem_vs_lattice.paths.continuation import Path, PathControls, PathFailed, PathPoint, Phase, depth_phases, follow_path
from fem_vs_lattice.paths.equilibrium import Equilibrium, NotConverged, PathSolver
from fem_vs_lattice.paths.measures import count_runs, detached, parabola_vertex, pull_off_index

__all__ = ["Path", "PathControls", "PathFailed", "PathPoint", "Phase", "depth_phases", "follow_path",
           "Equilibrium", "NotConverged", "PathSolver", "count_runs", "detached", "parabola_vertex",
           "pull_off_index"]
