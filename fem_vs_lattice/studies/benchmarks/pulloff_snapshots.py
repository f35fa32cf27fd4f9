"""sigma_yy at pull-off on the wrinkled and the flat bilayer, lattice and FEM (paper Fig. 5c and
6e-f analogs).

Runs the scene `pulloff` on the small cross-check's parameters (those of
reports/data/pulloff-crosscheck-small.json, so the states drawn are that record's) with both
solvers, writing their artefacts into artefacts/pulloff-snapshots/: the lattice's LAMMPS text
dumps pulloff-lattice-{wrinkled,flat}.dump (the pull-off state is the last frame,
`fem_vs_lattice.paths.indentation.follow_indentation`) and the FEM's VTU folders pulloff-fem-{wrinkled,flat}/
(the file named ``*-pull-off-*``). Stresses as in `jkr_snapshots`: the lattice's per-atom virial
over the atom's reference area (1 inside, 1/2 on the top row), the FEM's element-averaged Cauchy
sigma_yy at the deformed centroid; tension positive.

    python -m fem_vs_lattice.studies.benchmarks.pulloff_snapshots

writes reports/data/pulloff-snapshots.json (the points within ``DEPTH`` of the top, coordinates
relative to the indenter axis and the undeformed top, rounded); `report.pulloff` draws
reports/pulloff-snapshots.png from it. The pull-off forces of these runs are stored with the
snapshots, next to the committed record's, so a reader sees that they are the same states.
"""
from __future__ import annotations

import glob
import os

import numpy as np

from lattice.engine import NKTV2P_METAL
from lattice.builders import Material, bilayer

from fem_vs_lattice import artefacts
from fem_vs_lattice.studies.ladder import CROSSCHECK_FEM
from fem_vs_lattice.scenes.registry import get_scene
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, read_json, write_json
from fem_vs_lattice.studies.benchmarks.jkr_snapshots import read_dump_frame, vtu_sigma_yy

ROOT = REPOSITORY
OUT = os.path.join(ROOT, "reports", "data", "pulloff-snapshots.json")
SOURCE = os.path.join(ROOT, "reports", "data", "pulloff-crosscheck-small.json")
FOLDER = os.path.join(ROOT, "artefacts", "pulloff-snapshots")
#: depth below the undeformed top shown, in lattice spacings
DEPTH = 8.0
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.pulloff_snapshots"


def _count_frames(path):
    with open(path) as fh:
        return sum(line.startswith("ITEM: TIMESTEP") for line in fh)


def lattice_pull_off_state(dump_path, p):
    """Solid atoms of the last frame (the most tensile state): x, y, sigma_yy."""
    frame = read_dump_frame(dump_path, _count_frames(dump_path) - 1)
    reference = bilayer(p["L"], p["H"] - p["h"], p["h"], Material(p["Gs"], p["lam_s"]),
                        Material(p["Gf"], p["lam_f"])).positions
    solid = frame["id"] <= len(reference)  # the solid's atoms come first, the indenter's after
    # reference area: the quarter-elements an atom owns (1 inside, 1/2 on the top row)
    area = np.where(reference[:, 1] == p["H"], 0.5, 1.0)
    return frame["x"][solid], frame["y"][solid], frame["c_fvl_stress[2]"][solid] / (NKTV2P_METAL * area)


def fem_pull_off_state(vtu_folder):
    path = next(iter(sorted(glob.glob(os.path.join(vtu_folder, "*-pull-off-*.vtu")))), None)
    if path is None:
        raise FileNotFoundError(f"no *-pull-off-*.vtu in {vtu_folder}")
    return vtu_sigma_yy(path)


def _entry(x, y, s, x_axis, H, period):
    """Points within DEPTH of the top, x relative to the indenter axis in one period centred on
    it (the FEM's cell does not start half a period before its axis)."""
    x = np.mod(x - x_axis + 0.5 * period, period) - 0.5 * period
    keep = y >= H - DEPTH
    return {"x": np.round(x[keep], 3).tolist(), "y": np.round(y[keep] - H, 3).tolist(),
            "sigma_yy": np.round(s[keep], 4).tolist()}


def main():
    provenance = Provenance()
    source = read_json(SOURCE)
    out = {"command": COMMAND, "source": os.path.relpath(SOURCE, ROOT), "depth_shown": DEPTH,
           "states": {}}
    scene = get_scene("pulloff")
    for solver in ("lattice", "fem"):
        # a record from before the scene's FEM mesh parameter was made on the cross-check mesh
        overrides = scene.overrides_for(solver, {**CROSSCHECK_FEM, **source[solver]["params"]})
        with artefacts.writing_to(FOLDER):
            record = scene.run(solver, overrides)
        p, r = record["params"], record["result"]
        out[f"{solver}_params"] = p
        for name in ("wrinkled", "flat"):
            if solver == "lattice":
                x, y, s = lattice_pull_off_state(os.path.join(FOLDER, f"pulloff-lattice-{name}.dump"), p)
            else:
                x, y, s = fem_pull_off_state(os.path.join(FOLDER, f"pulloff-fem-{name}"))
            wrinkled = name == "wrinkled"
            # the result holds the wrinkled path's measures at its top level, the flat's under "flat"
            path, committed = (r, source[solver]["result"]) if wrinkled else (r["flat"], source[solver]["result"]["flat"])
            period = p["L"] * (1.0 - (p["strain"] if wrinkled else 0.0))
            depth = path["pull_off_depth"]
            # the indenter's lowest point starts initial_gap above the highest surface point
            top = max(r["start_surface"]["y"]) if wrinkled else p["H"]
            out["states"][f"{solver}/{name}"] = dict(
                _entry(x, y, s, path["x_axis"], p["H"], period), pull_off_force=path["pull_off_force"],
                committed_pull_off_force=committed["pull_off_force"], pull_off_depth=depth,
                indenter_center_y=top - p["H"] + p["initial_gap"] + p["R"] - depth)
        print(f"{solver}: pull-off {r['pull_off_force']:.4f}, flat {r['flat_pull_off_force']:.4f}", flush=True)
    write_json(OUT, {**out, "provenance": provenance.block()})
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
