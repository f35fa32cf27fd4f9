"""How stiff is the lattice's surface row at short wavelengths? Measured against the continuum.

The JKR contact edge carries the adhesive traction over a cohesive zone set by the law's short
range (for eps = 0.5 the most tensile traction, 2.37, is at gap 1.78 and falls to a tenth of it
by gap 3), so the solid's response at wavelengths of a few spacings matters there, where the
lattice is not a continuum. Problem: a block periodic in x (one period, width lambda; depth max(2 lambda, 16),
bottom row fixed), the surface row loaded by a normal force f_y = -p cos(k X) per atom
(spacing 1, so a surface pressure p cos(k X)), k = 2 pi / lambda (width: whole periods, at least 8), small p (linear response).
The continuum answer for a half space in plane strain (K. L. Johnson, Contact Mechanics, 1985,
Sec. 2.9) is a surface displacement u_y = -2 p / (E* k) cos(k X), E* = `plane_strain_modulus`;
the depth makes the fixed bottom's effect negligible (exp(-4 pi) or less).
Reported per lambda: the lattice's amplitude (the cos(k X) Fourier component of u_y of the surface
row) over the continuum's; above 1 the lattice surface is softer.

    python -m fem_vs_lattice.studies.benchmarks.jkr_surface_stiffness

writes reports/data/jkr-surface-stiffness.json.
"""
from __future__ import annotations

import math
import os

import numpy as np

from lattice.builders import Material, block
from lattice.engine import LatticeSession

from fem_vs_lattice.physics.references import plane_strain_modulus
from fem_vs_lattice.provenance import Provenance
from fem_vs_lattice.results import DATA, write_json

PATH = os.path.join(DATA, "jkr-surface-stiffness.json")
COMMAND = "python -m fem_vs_lattice.studies.benchmarks.jkr_surface_stiffness"
WAVELENGTHS = (2, 3, 4, 6, 8, 12, 16, 32, 64)


def surface_compliance_ratio(wavelength, G=2.0, lam=40.0, p=1e-4):
    """Lattice surface amplitude over the continuum half space's, for one wavelength."""
    if wavelength < 2 or wavelength != int(wavelength):
        raise ValueError(f"wavelength must be a whole number of spacings >= 2, got {wavelength!r}")
    # whole periods, at least 8 columns (a periodic block needs 3; comm cutoff 3)
    n = int(wavelength) * max(1, math.ceil(8 / wavelength))
    depth = max(2 * int(wavelength), 16)
    k = 2.0 * math.pi / wavelength
    lattice = block(n, depth, Material(G, lam), periodic_x=True)
    top = lattice.groups["top"]
    X = lattice.positions[top, 0]
    with LatticeSession(lattice, force_tolerance=1e-4 * p) as s:
        s.hold("bottom")
        # a dead load: the force per atom uses the reference x; its potential is -f . (y - H)
        s.commands("fix ref top store/state 0 x",
                   f"variable fy atom -{p:.17g}*cos({k:.17g}*f_ref)",
                   f"variable ey atom -v_fy*(y-{depth})",
                   "fix load top addforce 0.0 v_fy 0.0 energy v_ey",
                   "fix_modify load energy yes")
        stats = s.minimize(max_iterations=200000)
        uy = s.positions()[top, 1] - depth
    amplitude = 2.0 / n * float(np.sum(uy * np.cos(k * X)))   # the cos(kX) Fourier component
    continuum = -2.0 * p / (plane_strain_modulus(G, lam) * k)
    return {"wavelength": int(wavelength), "width": n, "depth": depth, "atoms": lattice.n_atoms, "load_amplitude": p,
            "lattice_amplitude": amplitude, "continuum_amplitude": continuum,
            "ratio": amplitude / continuum, "force_evaluations": stats.force_evaluations}


def main():
    provenance = Provenance()
    rows = []
    for wavelength in WAVELENGTHS:
        row = surface_compliance_ratio(wavelength)
        print(row, flush=True)
        rows.append(row)
    write_json(PATH, {"command": COMMAND, "G": 2.0, "lam": 40.0, "rows": rows,
                      "provenance": provenance.block()})


if __name__ == "__main__":
    main()
