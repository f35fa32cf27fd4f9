"""sigma_yy near the contact at pull-in and at pull-off, lattice and FEM (paper Fig. 3b analog).

Input: the snapshots the baseline cases of `jkr_discreteness` write (R = 50 on a 100 x 50 block):
artefacts/jkr-snapshots/lattice.dump (LAMMPS text dump, one frame per snapshot, with
`compute stress/atom`) and artefacts/jkr-snapshots/fem/*.vtu (`fem.export.write_vtu`: element
averages of the Cauchy sigma_yy). Regenerate them with

    python -m fem_vs_lattice.studies.benchmarks.jkr_discreteness lattice fem

States: pull-in = the first state after the pull-in jump (contact just formed), pull-off = the most
tensile state on retraction. Lattice stress: sigma_yy = s_yy / (nktv2p x area per atom) with
s_yy the per-atom virial stress x volume of LAMMPS (bonds, the neohookean improper and the L-J
pairs, tension positive) and the atom's reference area (1 inside, 1/2 on the surface row: the
quarter-elements it owns); over the current area it would be the Cauchy stress, so the two
differ by the area change J (the FEM's element-averaged J in the window of the R = 50 case runs
from 0.998 to 1.065, largest under the contact edges). The FEM's is the Cauchy stress
averaged over each element, placed at the element's deformed centroid; the half model is mirrored.

    python -m fem_vs_lattice.studies.benchmarks.jkr_snapshots

writes reports/data/jkr-snapshots.json (points within ``WINDOW`` of the contact, rounded); the
report section `report.jkr` draws reports/jkr-snapshots.png from it.
"""
from __future__ import annotations

import os

import meshio
import numpy as np

from lattice.builders import Material, block
from lattice.engine import NKTV2P_METAL

from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import read_json, write_json
from fem_vs_lattice.studies.benchmarks.jkr_discreteness import PATH as CASES_PATH
from fem_vs_lattice.studies.benchmarks.jkr_discreteness import ROOT, SNAPSHOTS

OUT = os.path.join(ROOT, "reports", "data", "jkr-snapshots.json")
#: half-width and depth of the window shown, in units of Eq. 6's pull-off half-width
WINDOW = (3.0, 2.0)
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.jkr_snapshots"


def read_dump_frame(path, index):
    """Frame ``index`` of a LAMMPS text dump: dict column -> array, sorted by atom id."""
    with open(path) as fh:
        lines = fh.read().split("\n")
    starts = [i for i, line in enumerate(lines) if line.startswith("ITEM: TIMESTEP")]
    if not 0 <= index < len(starts):
        raise ValueError(f"{path} has {len(starts)} frames, asked for frame {index}")
    i = starts[index]
    n = int(lines[i + 3])
    header = lines[i + 8].split()[2:]
    data = np.array([row.split() for row in lines[i + 9:i + 9 + n]], dtype=float)
    data = data[np.argsort(data[:, header.index("id")])]
    return {name: data[:, k] for k, name in enumerate(header)}


def _window(x, y, x_axis, H, a_cr):
    half, depth = WINDOW[0] * a_cr, WINDOW[1] * a_cr
    return (np.abs(x - x_axis) <= half) & (y >= H - depth)


def lattice_state(case, label, dump_path):
    p = case["params"]
    labels = [s["label"] for s in case["snapshots"]]
    frame = read_dump_frame(dump_path, labels.index(label))
    solid = frame["type"] == 1
    x, y = frame["x"][solid], frame["y"][solid]
    # reference area per atom: the quarter-elements it owns (atom ids are the builder's order)
    reference = block(p["L"], p["H"], Material(p["G"], p["lam"])).positions
    area = np.ones(solid.sum())
    area[reference[:, 1] == p["H"]] = 0.5
    sigma_yy = frame["c_fvl_stress[2]"][solid] / (NKTV2P_METAL * area)
    indenter = np.column_stack([frame["x"][~solid], frame["y"][~solid]])
    return x, y, sigma_yy, indenter


def vtu_sigma_yy(path):
    """x, y of the deformed element centroids and the element sigma_yy of a `fem.export` VTU."""
    mesh = meshio.read(path)
    cells = mesh.cells_dict.get("triangle6", mesh.cells_dict.get("triangle"))[:, :3]
    xy = mesh.points[:, :2] + mesh.point_data["displacement"][:, :2]
    centroid = xy[cells].mean(axis=1)
    return centroid[:, 0], centroid[:, 1], np.asarray(mesh.cell_data["sigma_yy"][0])


def fem_state(case, name):
    path = next(f for f in case["snapshots"] if f"-{name}-" in os.path.basename(f))
    x, y, sigma_yy = vtu_sigma_yy(path)
    # the half model (x >= x_axis = 0) is mirrored about its axis
    x, y, sigma_yy = np.concatenate([x, -x]), np.concatenate([y, y]), np.concatenate([sigma_yy] * 2)
    return x, y, sigma_yy


def _pull_in_label(case):
    jumps = case["jumps"]
    if case["solver"] == "lattice":
        k = next(i for i, j in enumerate(jumps) if j.get("kind") == "pull-in")
        return f"approach-after-jump-{k + 1}"
    return "approach-after-jump"


def snapshot_states(cases, dump_path):
    """The compact record: per solver and state, points in the window with their sigma_yy."""
    out = {"command": COMMAND, "inputs": "python -m fem_vs_lattice.studies.benchmarks.jkr_discreteness lattice fem",
           "window_in_a_cr": list(WINDOW), "states": {}}
    for solver in ("lattice", "fem"):
        case = cases[solver]
        p = case["params"]
        a_cr = case["eq6_pull_off_contact_radius"]
        for state, label in (("pull-in", _pull_in_label(case)),
                             ("pull-off", "most-tensile" if solver == "lattice" else "pull-off")):
            if solver == "lattice":
                x, y, s, indenter = lattice_state(case, label, dump_path)
                x_axis = p["L"] / 2
            else:
                x, y, s = fem_state(case, label)
                x_axis, indenter = 0.0, None
            keep = _window(x, y, x_axis, p["H"], a_cr)
            entry = {"x": np.round(x[keep] - x_axis, 3).tolist(), "y": np.round(y[keep] - p["H"], 3).tolist(),
                     "sigma_yy": np.round(s[keep], 4).tolist(), "label": label,
                     "depth": _depth(case, label)}
            if indenter is not None:
                near = ((np.abs(indenter[:, 0] - x_axis) <= WINDOW[0] * a_cr)
                        & (indenter[:, 1] <= p["H"] + WINDOW[1] * a_cr))
                entry["indenter_x"] = np.round(indenter[near, 0] - x_axis, 3).tolist()
                entry["indenter_y"] = np.round(indenter[near, 1] - p["H"], 3).tolist()
            out["states"][f"{solver}/{state}"] = entry
        out[f"{solver}_params"] = p
    return out


def main():
    provenance = Provenance()
    states = snapshot_states(read_json(CASES_PATH)["cases"], os.path.join(SNAPSHOTS, "lattice.dump"))
    write_json(OUT, {**states, "provenance": provenance.block()})
    print(f"wrote {OUT}")


def _depth(case, label):
    if case["solver"] == "lattice":
        return next(s["depth"] for s in case["snapshots"] if s["label"] == label)
    name = os.path.basename(next(f for f in case["snapshots"] if f"-{label}-" in os.path.basename(f)))
    return float(name.rsplit("depth", 1)[1][:-4])


if __name__ == "__main__":
    main()
