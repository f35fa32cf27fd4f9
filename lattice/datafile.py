"""LAMMPS data files in the layout of the paper's published ones (atom_style molecular).

Atoms: `id mol type x y z`; Bonds: `id type a b`; Impropers: `id type bl tr tl br`. Atom ids are
one-based array positions, so a data file written here and one of the published files can be
swapped. Writing goes through numpy's savetxt into one buffer: about a second per million atoms.
"""
from __future__ import annotations

import io

import numpy as np

from .builders import Lattice


def _block(title, rows, fmt):
    buf = io.StringIO()
    np.savetxt(buf, rows, fmt=fmt)
    return f"\n{title}\n\n" + buf.getvalue()


def data_file_text(lattice: Lattice, box=None, zlo=-0.5, zhi=0.5) -> str:
    """The data file as a string. `box` overrides lattice.box, e.g. to leave room above."""
    (xlo, xhi), (ylo, yhi) = box or lattice.box
    n, m, e = lattice.n_atoms, len(lattice.bonds), len(lattice.elements)
    n_atom_types = max(2, int(lattice.atom_type.max()))
    header = (
        "LAMMPS data file: neo-Hookean lattice (fem_vs_lattice)\n\n"
        f"{n} atoms\n{m} bonds\n{e} impropers\n\n"
        f"{n_atom_types} atom types\n{len(lattice.bond_K)} bond types\n"
        f"{len(lattice.materials)} improper types\n\n"
        f"{xlo:.10g} {xhi:.10g} xlo xhi\n{ylo:.10g} {yhi:.10g} ylo yhi\n{zlo} {zhi} zlo zhi\n"
    )
    ids = np.arange(1, n + 1)
    atoms = np.column_stack([ids, np.ones(n, int), lattice.atom_type,
                             lattice.positions[:, 0], lattice.positions[:, 1], np.zeros(n)])
    masses = np.column_stack([np.arange(1, n_atom_types + 1), np.ones(n_atom_types)])
    bonds = np.column_stack([np.arange(1, m + 1), lattice.bond_type, lattice.bonds + 1])
    impropers = np.column_stack([np.arange(1, e + 1), lattice.element_type, lattice.elements + 1])
    return (header
            + _block("Masses", masses, "%d %g")
            + _block("Atoms # molecular", atoms, "%d %d %d %.15g %.15g %g")
            + (_block("Bonds", bonds, "%d") if m else "")
            + (_block("Impropers", impropers, "%d") if e else ""))


def write_data_file(path, lattice: Lattice, box=None) -> None:
    """The data file at ``path``: a plain write, for the session's own scratch folder, where the
    one reader (LAMMPS's ``read_data``, right after) waits for it; it is no stored result."""
    with open(path, "w") as fh:
        fh.write(data_file_text(lattice, box))


def coefficient_commands(lattice: Lattice) -> list[str]:
    """`bond_coeff` and `improper_coeff` lines: harmonic K with r0 = 0; neohookean G lam A0
    (A0 = 1 on the uniform lattice, the element's spacing squared on a graded one)."""
    cmds = [f"bond_coeff {t} {K:.15g} 0.0" for t, K in enumerate(lattice.bond_K, start=1)]
    cmds += [f"improper_coeff {t} {m.G:.15g} {m.lam:.15g} {A0:.15g}"
             for t, (m, A0) in enumerate(zip(lattice.materials, lattice.type_area), start=1)]
    return cmds
