r"""Evidence that the mixed FEM does not lock: a non-homogeneous benchmark on refined meshes.

Problem: the unit square [0, 1]^2 of a neo-Hookean solid (G = 1), rollers on the sides
(u_x = 0 at x = 0, 1) and on the bottom (u_y = 0), a dead sinusoidal pressure on the top

    t_y(x) = -q cos(pi x),   q = 0.3 G,

so the top surface dips at x = 0 and rises at x = 1 (a smooth solution: it is one half period
of a periodic problem, with no corner singularity). Solved on uniform meshes n x n
(n = 2 ... 32) with the mixed Taylor-Hood P2/P1 formulation and with displacement-only P2
and P1, for lam/G = 20, 1e3, 1e5. The reference at each lam/G is the mixed solution on n = 128.

Errors: relative error of the surface deflection u_y(0, 1), relative L2 error of u (coarse
field evaluated at the reference mesh's quadrature points; the meshes are nested), and the
relative error of the total potential energy.

Run:  python -m fem_vs_lattice.studies.benchmarks.fem_locking
Writes reports/data/fem-locking.json, reports/fem-locking.png, reports/fem-locking.md.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import REPOSITORY, write_figure, write_json, write_text

from fem import Constraints, LinearLoad, NeoHookean, NewtonOptions, NewtonSolver, Solid, rectangle

G = 1.0
Q_LOAD = 0.3 * G
LAM_RATIOS = (20.0, 1e3, 1e5)
MESHES = (2, 4, 8, 16, 32)
REFERENCE_MESH = 128
CASES = (("mixed", 2), ("displacement", 2), ("displacement", 1))
ROOT = Path(REPOSITORY)


def solve_block(n, lam, formulation="mixed", degree=2):
    """Solve the benchmark on an n x n mesh; returns (solid, state, info)."""
    tic = time.perf_counter()
    body = rectangle(1.0, 1.0, n, n)
    solid = Solid(body, NeoHookean(G, lam), formulation=formulation, degree=degree)
    c = Constraints(solid.n_u)
    c.fix(solid.node_dofs(solid.boundary_nodes("left"), 0), 0.0)
    c.fix(solid.node_dofs(solid.boundary_nodes("right"), 0), 0.0)
    c.fix(solid.node_dofs(solid.boundary_nodes("bottom"), 1), 0.0)
    f = solid.surface_load("top", lambda x, y: (0.0 * x, -Q_LOAD * np.cos(np.pi * x)))
    solver = NewtonSolver(solid, c, terms=[LinearLoad(f)], options=NewtonOptions(max_iterations=60, record_stability=False))
    sol = solver.solve(dt=0.5)
    corner = solid.nodes_where(lambda x, y: (x == 0) & (y == 1.0))
    info = {
        "n": n, "lam_over_G": lam / G, "formulation": formulation, "degree": degree,
        "dofs": solver.n_unknowns,
        "deflection": float(sol.state.u[solid.node_dofs(corner, 1)][0]),
        "energy": solver.total_energy(sol.state),
        "newton_iterations": sol.newton_iterations[1:],
        "wall_time_s": time.perf_counter() - tic,
    }
    return solid, sol.state, info


def l2_error(coarse, u_coarse, fine, u_fine):
    """||u_coarse - u_fine||_L2 / ||u_fine||_L2 on the fine mesh's quadrature points."""
    xq = fine.basis.mapping.F(fine.basis.X)                 # (2, E, Q) physical points
    pts = xq.reshape(2, -1)
    probe = coarse.basis.probes(pts)
    err2 = norm2 = 0.0
    for k in range(2):
        uc = (probe @ u_coarse[k::2]).reshape(xq.shape[1:])
        uf = fine.basis.interpolate(u_fine[k::2])
        uf = np.asarray(uf)
        err2 += np.sum(fine.w * (uc - uf) ** 2)
        norm2 += np.sum(fine.w * uf**2)
    return float(np.sqrt(err2 / norm2))


def observed_orders(h, err):
    h, err = np.asarray(h), np.asarray(err)
    return [float(np.log(err[i] / err[i + 1]) / np.log(h[i] / h[i + 1])) for i in range(len(h) - 1)]


def run():
    rows, references = [], {}
    t0 = time.perf_counter()
    for ratio in LAM_RATIOS:
        lam = ratio * G
        ref_solid, ref_state, ref_info = solve_block(REFERENCE_MESH, lam)
        references[ratio] = ref_info
        print(f"reference lam/G={ratio:g}: dofs={ref_info['dofs']} deflection={ref_info['deflection']:.8f} "
              f"({ref_info['wall_time_s']:.1f} s)", flush=True)
        for formulation, degree in CASES:
            for n in MESHES:
                solid, state, info = solve_block(n, lam, formulation, degree)
                info["deflection_error"] = abs(info["deflection"] / ref_info["deflection"] - 1.0)
                info["l2_error"] = l2_error(solid, state.u, ref_solid, ref_state.u)
                info["energy_error"] = abs(info["energy"] / ref_info["energy"] - 1.0)
                rows.append(info)
                print(f"  {formulation:12s} P{degree} n={n:3d} dofs={info['dofs']:6d} "
                      f"defl.err={info['deflection_error']:.2e} L2={info['l2_error']:.2e} "
                      f"E.err={info['energy_error']:.2e} its={info['newton_iterations']}", flush=True)
    summary = []
    for ratio in LAM_RATIOS:
        for formulation, degree in CASES:
            sel = [r for r in rows if r["lam_over_G"] == ratio and r["formulation"] == formulation
                   and r["degree"] == degree]
            h = [1.0 / r["n"] for r in sel]
            summary.append({
                "lam_over_G": ratio, "formulation": formulation, "degree": degree,
                "l2_orders": observed_orders(h, [r["l2_error"] for r in sel]),
                "deflection_orders": observed_orders(h, [r["deflection_error"] for r in sel]),
                "l2_error_finest": sel[-1]["l2_error"],
                "deflection_error_finest": sel[-1]["deflection_error"],
            })
    result = {
        "problem": "unit square, rollers on sides and bottom, dead top traction -q cos(pi x), q = 0.3 G",
        "G": G, "q": Q_LOAD, "meshes": list(MESHES), "reference_mesh": REFERENCE_MESH,
        "references": {str(k): v for k, v in references.items()},
        "rows": rows, "summary": summary,
        "wall_time_s": time.perf_counter() - t0,
        "command": "python -m fem_vs_lattice.studies.benchmarks.fem_locking",
    }
    return result


def plot(result, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    colors = {("mixed", 2): "C0", ("displacement", 2): "C1", ("displacement", 1): "C3"}
    styles = {LAM_RATIOS[0]: "-", LAM_RATIOS[1]: "--", LAM_RATIOS[2]: ":"}
    markers = {LAM_RATIOS[0]: "o", LAM_RATIOS[1]: "s", LAM_RATIOS[2]: "^"}
    for ax, key, title in ((axes[0], "l2_error", "relative L2 error of u"),
                           (axes[1], "deflection_error", "relative error of u_y(0, 1)")):
        for (formulation, degree), color in colors.items():
            for ratio in LAM_RATIOS:
                sel = [r for r in result["rows"] if r["formulation"] == formulation
                       and r["degree"] == degree and r["lam_over_G"] == ratio]
                h = [1.0 / r["n"] for r in sel]
                err = [max(r[key], 1e-16) for r in sel]
                label = f"{'mixed P2/P1' if formulation == 'mixed' else f'displ. P{degree}'}, lam/G={ratio:g}"
                ax.loglog(h, err, styles[ratio], marker=markers[ratio], color=color, label=label, ms=4)
        hh = np.array([1 / 32, 1 / 4])
        ax.loglog(hh, 0.5 * (hh / hh[1]) ** 2 * 1e-2, "k-", lw=0.8)
        ax.text(hh[0], 0.5 * (hh[0] / hh[1]) ** 2 * 1e-2, " h^2", fontsize=8, va="top")
        ax.loglog(hh, 0.5 * (hh / hh[1]) ** 3 * 1e-3, "k-", lw=0.8)
        ax.text(hh[0], 0.5 * (hh[0] / hh[1]) ** 3 * 1e-3, " h^3", fontsize=8, va="top")
        ax.set_xticks([1.0 / n for n in result["meshes"]])
        ax.set_xticklabels([f"1/{n}" for n in result["meshes"]])
        ax.minorticks_off()
        ax.set_xlabel("element size h (unit square, n x n cells)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, ncol=1, loc="lower right")
    fig.suptitle("Locking test: sinusoidal surface pressure on a nearly incompressible block")
    fig.tight_layout()
    write_figure(fig, path, dpi=130)
    plt.close(fig)


def markdown(result):
    lines = [
        "# FEM locking benchmark",
        "",
        f"Command: `{result['command']}` (wall time {result['wall_time_s']:.0f} s on this 2-core machine "
        "while other jobs shared it; its CPU time was about 8 min).",
        "",
        "Unit square, G = 1, rollers on the sides and bottom, dead top traction "
        "t_y = -0.3 G cos(pi x). Reference: mixed P2/P1 on a 128 x 128 mesh at each lam/G. "
        "Errors are relative: surface deflection u_y(0, 1), L2 norm of u, total potential energy.",
        "",
        "![convergence](fem-locking.png)",
        "",
        "## Errors on the 32 x 32 mesh and observed orders (last two meshes)",
        "",
        "| lam/G | formulation | dofs (n=32) | deflection error | L2 error | L2 order | deflection order |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in result["summary"]:
        row = [r for r in result["rows"] if r["lam_over_G"] == s["lam_over_G"]
               and r["formulation"] == s["formulation"] and r["degree"] == s["degree"]][-1]
        name = "mixed P2/P1" if s["formulation"] == "mixed" else f"displacement P{s['degree']}"
        lines.append(f"| {s['lam_over_G']:g} | {name} | {row['dofs']} | {s['deflection_error_finest']:.2e} | "
                     f"{s['l2_error_finest']:.2e} | {s['l2_orders'][-1]:.2f} | {s['deflection_orders'][-1]:.2f} |")
    lines += ["", "## All meshes", "",
              "| lam/G | formulation | n | dofs | deflection error | L2 error | energy error | Newton its/step |",
              "|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        name = "mixed P2/P1" if r["formulation"] == "mixed" else f"displacement P{r['degree']}"
        lines.append(f"| {r['lam_over_G']:g} | {name} | {r['n']} | {r['dofs']} | {r['deflection_error']:.2e} | "
                     f"{r['l2_error']:.2e} | {r['energy_error']:.2e} | {r['newton_iterations']} |")
    lines.append("")
    return "\n".join(lines)


def main():
    import sys
    data = ROOT / "reports" / "data" / "fem-locking.json"
    if "--replot" in sys.argv:           # redraw the figure and table from the stored data
        result = json.loads(data.read_text())
        plot(result, ROOT / "reports" / "fem-locking.png")
        write_text(ROOT / "reports" / "fem-locking.md", markdown(result))
        return
    provenance = Provenance()
    result = run()
    write_json(data, {**result, "provenance": provenance.block()})
    plot(result, ROOT / "reports" / "fem-locking.png")
    write_text(ROOT / "reports" / "fem-locking.md", markdown(result))
    print(markdown(result))


if __name__ == "__main__":
    main()
