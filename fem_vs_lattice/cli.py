"""Command line: `fem-vs-lattice scenes | run SCENE --solver ... | report [--quick]`."""
from __future__ import annotations

import argparse
import json
import sys

from .registry import SCENES, get_scene
from .results import write_json
from .scenes import SOLVERS, NotImplementedForSolver, SceneError, parse_assignments


def _cmd_scenes(args):
    for scene in SCENES.values():
        print(f"{scene.name}: {scene.doc}")
        for p in scene.parameters:
            print(f"    {p.describe()}")
        print(f"    result keys: {', '.join(scene.result_keys)}")
    return 0


def _cmd_run(args):
    scene = get_scene(args.scene)
    record = scene.run(args.solver, parse_assignments(args.set))
    if args.json:
        write_json(args.json, record)
    print(json.dumps(record, indent=1))
    return 0


def _cmd_report(args):
    from .report import build_report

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
    report = sub.add_parser("report", help="regenerate the comparison report (reports/REPORT.md)")
    report.add_argument("--quick", action="store_true",
                        help="small scenes run on the spot, into reports/quick/ (a few minutes)")
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    handlers = {"scenes": _cmd_scenes, "run": _cmd_run, "report": _cmd_report}
    try:
        return handlers[args.command](args)
    except NotImplementedForSolver as exc:
        print(f"fem-vs-lattice: {exc}", file=sys.stderr)
        return 3
    except SceneError as exc:
        print(f"fem-vs-lattice: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
