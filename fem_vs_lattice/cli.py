"""Command line: `fem-vs-lattice scenes | run SCENE ... | sweep SCENE ... | report [--quick]`."""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback

from fem_vs_lattice import artefacts, memory
from fem_vs_lattice.mpi_launch import check_ranks, relaunch, relaunched_ranks
from fem_vs_lattice.paths import PathFailed
from fem_vs_lattice.paths.indentation import IndentationFailed
from fem_vs_lattice.provenance import Provenance, command_line
from fem_vs_lattice.results import write_json
from fem_vs_lattice.scenes.base import (SOLVERS, NoResult, NotImplementedForSolver, SceneError,
                                        parse_assignments, solver_failures)
from fem_vs_lattice.scenes.registry import SCENES, get_scene
from fem_vs_lattice.store import code_version, is_current_record, lookup, record_path

#: exit code of a sweep in which some point failed (each failure is in its output)
SWEEP_POINT_FAILED = 4
#: exit code of a run that reached no result (the message says why)
NO_RESULT = 1
#: exit code of Ctrl-C (128 + SIGINT), as a shell gives it
INTERRUPTED = 130

def check_writable(path, what):
    """Refuse, before any work, an output file that cannot be written: a folder, or a file in a
    folder where this process cannot create one (tried: a temporary file made and removed in
    the nearest folder that exists, since permissions alone do not tell, e.g. under /proc)."""
    path = os.path.abspath(path)
    if os.path.isdir(path):
        raise SceneError(f"{what} {path} is a folder; give a file name")
    folder = os.path.dirname(path)
    while not os.path.exists(folder):
        folder = os.path.dirname(folder)
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".fem-vs-lattice-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise SceneError(f"{what} {path} cannot be written ({folder}: {exc.strerror})") from None
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise SceneError(f"{what} {path} cannot be written (no write permission)")


def _artefacts_folder(scene, args):
    """The artefacts folder asked for (None: none), checked before any work."""
    if args.artefacts is None:
        return None
    if not scene.writes_artefacts:
        raise SceneError(f"scene {scene.name} writes no artefacts (a homogeneous state has nothing "
                         f"to look at); run it without --artefacts")
    folder = args.artefacts or artefacts.default_folder(args.scene, args.solver)
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise SceneError(f"--artefacts {folder} is a file, not a folder")
    return folder


def _announce_size(scene, solver, params, allow_large):
    """Say the problem's size on stderr before the run; refuse one that does not fit in memory
    unless ``allow_large``."""
    size = memory.with_memory(scene.estimate(solver, params))
    if not size:
        return
    print(f"{scene.name}/{solver}: {memory.describe(size)}", file=sys.stderr, flush=True)
    if not memory.fits(size) and not allow_large:
        raise SceneError(f"{scene.name}/{solver} needs about {size['memory_bytes'] / 2**30:.1f} GB, "
                         f"more than the {memory.available_bytes() / 2**30:.1f} GB this machine has "
                         f"free: reduce L or H, or pass --allow-large to try anyway")


def _cmd_scenes(args, argv):
    for scene in SCENES.values():
        print(f"{scene.name}: {scene.doc}")
        for p in scene.parameters:
            print(f"    {p.describe()}")
        print(f"    result keys: {', '.join(scene.result_keys)}")
    return 0


def _cmd_run(args, argv):
    provenance = Provenance(command_line(argv))
    scene = get_scene(args.scene)
    overrides = parse_assignments(args.set)
    params = scene.resolve(args.solver, overrides)  # bad input stops here, before any launch
    check_ranks(args.np)
    if args.np > 1 and args.solver != "lattice":
        raise SceneError(f"--np runs LAMMPS on several MPI ranks: only --solver lattice, "
                         f"got --solver {args.solver}")
    if args.json:
        check_writable(args.json, "--json")
    folder = _artefacts_folder(scene, args)
    relaunched = relaunched_ranks() is not None
    if not relaunched:
        _announce_size(scene, args.solver, params, args.allow_large)
    # the record is kept in the run cache (keyed by the parameters and the rank count), so a run
    # whose --json could not be written is recovered by the same command
    cache_file = record_path(args.scene, args.solver, params, ranks=args.np)

    # artefacts need the run itself; the ranks of a relaunch always run (their parent looked)
    record = None
    if not args.refresh and folder is None and not relaunched:
        record = lookup(cache_file, lambda r: is_current_record(r, args.scene, args.solver, params,
                                                                 ranks=args.np))
    hit = record is not None
    if not hit:
        if args.np > 1 and not relaunched:
            return relaunch(argv, args.np)
        with artefacts.writing_to(folder):
            record = (_run_as_rank(scene, args, params) if relaunched
                      else scene.run(args.solver, params))
        if record is None:      # a rank other than 0
            return 0
        record = provenance.stamp({**record, "mpi_ranks": args.np,
                                   "code_version": code_version(args.solver)}, from_cache=False)
        write_json(cache_file, record)
    else:
        record = provenance.stamp(record, from_cache=True)
        print(f"{scene.name}/{args.solver}: from the run cache ({cache_file}); --refresh reruns",
              file=sys.stderr)
    if args.json:
        write_json(args.json, record)
    print(json.dumps(record, indent=1))
    if folder is not None:
        print(f"artefacts in {os.path.abspath(folder)}", file=sys.stderr)
    return 0


#: seconds another rank waits, after an error, for rank 0 to tell it and end every rank: long
#: enough for a rank 0 slowed by other jobs on the cores, short beside a run
RANK_ZERO_GRACE_S = 30.0


def _run_as_rank(scene, args, params):
    """One rank of `run --np N`: returns the record on rank 0, None on the others (which print
    nothing). A failure on any rank ends all of them (MPI_Abort): the others may be waiting in a
    collective call that would never return."""
    from lammps import MPIAbortException

    from lattice import mpi_world

    if mpi_world.size() != args.np:
        raise SceneError(f"this rank belongs to an MPI world of {mpi_world.size()} ranks, "
                         f"not the {args.np} asked for")
    root = mpi_world.rank() == 0
    if not root:
        sys.stdout = open(os.devnull, "w")
    try:
        record = scene.run(args.solver, params)
    except BaseException as exc:
        # an error every rank meets (bad input, a failed minimisation) is told by rank 0; one
        # that only this rank met (LAMMPS error->one) by this rank
        if not (root or _chain_holds(exc, MPIAbortException)):
            # let rank 0 tell it and end every rank; if it is still running after the grace, it
            # did not meet this error (it may wait in a collective call): tell it here
            time.sleep(RANK_ZERO_GRACE_S)
        print(f"fem-vs-lattice (MPI rank {mpi_world.rank()} of {mpi_world.size()}):\n"
              + traceback.format_exc(), file=sys.stderr, flush=True)
        mpi_world.abort(2 if isinstance(exc, SceneError) else 1)
    return record if root else None


def _chain_holds(exc, kind) -> bool:
    """Is `exc`, or an exception it was raised from, a `kind`?"""
    while exc is not None:
        if isinstance(exc, kind):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def _cmd_sweep(args, argv):
    from fem_vs_lattice.studies.sweep import grid, points_from_cache, run_sweep

    provenance = Provenance(command_line(argv))
    varied = {}
    for item in args.vary:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise SceneError(f"--vary expects KEY=V1,V2,..., got {item!r}")
        varied[key.strip()] = [v.strip() for v in values.split(",")]
    out = run_sweep(args.scene, args.solver, grid(parse_assignments(args.set), varied),
                    jobs=args.jobs)
    out["command"] = provenance.command   # what made the file, to rerun it
    out["provenance"] = provenance.block(from_cache=points_from_cache(out["points"]))
    if args.json:
        write_json(args.json, out)
        print(f"sweep written to {args.json}", file=sys.stderr)
    for entry in out["points"]:
        summary = ("FAILED " + entry["error"]) if "error" in entry else json.dumps(entry["result"])[:200]
        print(f"{json.dumps(entry['overrides'])}: {summary}")
    if out["failed"]:
        print(f"fem-vs-lattice: {out['failed']} of {len(out['points'])} sweep points failed",
              file=sys.stderr)
        return SWEEP_POINT_FAILED
    return 0


def _cmd_report(args, argv):
    from fem_vs_lattice.report.build import build_report

    print(f"report written to {build_report(quick=args.quick)}")
    return 0


def build_parser():
    parser = argparse.ArgumentParser(prog="fem-vs-lattice", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("scenes", help="list scenes, their parameters, defaults and units")
    run = sub.add_parser("run", help="run one scene with one solver")
    run.add_argument("scene")
    run.add_argument("--solver", choices=SOLVERS, default="lattice")
    run.add_argument("--set", action="append", metavar="KEY=VALUE", default=[],
                     help="override a parameter (repeatable)")
    run.add_argument("--json", metavar="PATH", help="also write the run record here")
    run.add_argument("--np", type=int, default=1, metavar="N",
                     help="run LAMMPS on N MPI ranks (the mpich wheel's mpiexec; lattice only)")
    run.add_argument("--artefacts", nargs="?", const="", default=None, metavar="DIR",
                     help="write VTU files (FEM) / LAMMPS dumps (lattice) of the headline states "
                          "into DIR (default: artefacts/runs/SCENE-SOLVER/); always reruns")
    run.add_argument("--refresh", action="store_true",
                     help="rerun even if the run cache holds this run's record")
    run.add_argument("--allow-large", action="store_true",
                     help="run even where the problem's estimated memory exceeds what is free")
    sweep = sub.add_parser("sweep", help="run one scene over a grid of parameter points "
                                         "(cached, in parallel processes)")
    sweep.add_argument("scene")
    sweep.add_argument("--solver", choices=SOLVERS, default="lattice")
    sweep.add_argument("--set", action="append", metavar="KEY=VALUE", default=[],
                       help="a parameter shared by every point (repeatable)")
    sweep.add_argument("--vary", action="append", metavar="KEY=V1,V2,...", default=[],
                       help="a parameter's values; several --vary make a grid (repeatable)")
    sweep.add_argument("--jobs", type=int, default=1, metavar="N",
                       help="points run at once, in worker processes (1 to the core count)")
    sweep.add_argument("--json", metavar="PATH",
                       help='write {"points": [run record or failure, ...]} here')
    report = sub.add_parser("report", help="regenerate the comparison report (reports/REPORT.md)")
    report.add_argument("--quick", action="store_true",
                        help="small scenes run on the spot, into reports/quick/ (a few minutes)")
    return parser


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    handlers = {"scenes": _cmd_scenes, "run": _cmd_run, "sweep": _cmd_sweep,
                "report": _cmd_report}
    try:
        return handlers[args.command](args, argv)
    except NotImplementedForSolver as exc:
        print(f"fem-vs-lattice: {exc}", file=sys.stderr)
        return 3
    except SceneError as exc:
        print(f"fem-vs-lattice: {exc}", file=sys.stderr)
        return 2
    except (IndentationFailed, PathFailed) as exc:
        print(f"fem-vs-lattice: the path could not be followed, no result: {exc}", file=sys.stderr)
        return NO_RESULT
    except NoResult as exc:
        print(f"fem-vs-lattice: no result: {exc}", file=sys.stderr)
        return NO_RESULT
    except KeyboardInterrupt:
        print("fem-vs-lattice: interrupted; nothing written for the unfinished run", file=sys.stderr)
        return INTERRUPTED
    except RuntimeError as exc:
        if not isinstance(exc, solver_failures(loaded_only=True)):
            raise
        print(f"fem-vs-lattice: the solver failed, no result: {exc}", file=sys.stderr)
        return NO_RESULT


if __name__ == "__main__":
    sys.exit(main())
