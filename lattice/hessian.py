"""The lattice's own stiffness (Hessian of its energy) at a given configuration, assembled in numpy.

LAMMPS gives energies and forces; a bifurcation analysis needs second derivatives, which the
plugin does not provide. The energy is the one the LAMMPS styles compute (PHYSICS.md):

  springs   E = K |x_a - x_b|^2                 (harmonic, r0 = 0): Hessian 2K [[I, -I], [-I, I]],
                                                 the same in every configuration;
  area      E = A0 [lam/2 (ln J)^2 - G ln J - G], J = A / A0, A = 1/2 a x b,
            a = x1 - x2, b = x4 - x3 (published atom order), A0 of the element's type
            (1 on the uniform lattice, spacing^2 on a graded one):
            Hessian = E''(A) dA (x) dA + E'(A) d2A, with E'(A) = (lam ln J - G)/J and
            E''(A) = (lam + G - lam ln J) / (J^2 A0).

`energy_and_forces` evaluates the same energy so that a test can check this module against the
LAMMPS plugin; nothing else in the project should call it instead of LAMMPS.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .builders import Lattice

# d(a x b)/da = R b with R the rotation by -90 degrees: a x b = a^T R b
_R = np.array([[0.0, 1.0], [-1.0, 0.0]])
# d2A over an element's 8 dofs, constant (A is bilinear in a and b): a = S_a x, b = S_b x with
# S_a = (e1 - e2), S_b = (e4 - e3) per atom slot
_S_A, _S_B = np.array([1.0, -1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0, 1.0])
_D2A = 0.5 * (np.kron(np.outer(_S_A, _S_B), _R) + np.kron(np.outer(_S_B, _S_A), _R.T))


def _minimum_image(lattice: Lattice, d, box_length):
    if lattice.periodic_x:
        length = box_length or lattice.box[0][1] - lattice.box[0][0]
        d[:, 0] -= length * np.round(d[:, 0] / length)
    return d


def _element_vectors(lattice: Lattice, x, box_length):
    """Diagonal vectors a = x1 - x2, b = x4 - x3 of every element, minimum image in x."""
    e = lattice.elements
    return (_minimum_image(lattice, x[e[:, 0]] - x[e[:, 1]], box_length),
            _minimum_image(lattice, x[e[:, 3]] - x[e[:, 2]], box_length))


def _area_law(lattice: Lattice, A):
    mats = lattice.materials
    G = np.array([m.G for m in mats])[lattice.element_type - 1]
    lam = np.array([m.lam for m in mats])[lattice.element_type - 1]
    if np.any(A <= 0):
        bad = int(np.argmin(A))
        raise ValueError(f"element {bad} (atoms {lattice.elements[bad] + 1}) has non-positive "
                         f"area {A[bad]:.3g}")
    A0 = lattice.type_area[lattice.element_type - 1]
    J = A / A0
    lnJ = np.log(J)
    energy = A0 * (0.5 * lam * lnJ**2 - G * lnJ - G)
    dE = (lam * lnJ - G) / J
    d2E = (lam + G - lam * lnJ) / (J**2 * A0)
    return energy, dE, d2E


def _spring_vectors(lattice: Lattice, x, box_length):
    return _minimum_image(lattice, x[lattice.bonds[:, 0]] - x[lattice.bonds[:, 1]], box_length)


def energy_and_forces(lattice: Lattice, x, box_length=None):
    """Total energy and (n, 2) forces of the lattice at positions x (springs + area terms).

    box_length: current periodic length in x (default: the reference one)."""
    K = lattice.bond_K[lattice.bond_type - 1]
    d = _spring_vectors(lattice, x, box_length)
    energy = float(np.sum(K * np.sum(d * d, axis=1)))
    f = np.zeros_like(x, dtype=float)
    np.add.at(f, lattice.bonds[:, 0], -2 * K[:, None] * d)
    np.add.at(f, lattice.bonds[:, 1], 2 * K[:, None] * d)
    a, b = _element_vectors(lattice, x, box_length)
    A = 0.5 * np.einsum("ei,ij,ej->e", a, _R, b)
    e_area, dE, _ = _area_law(lattice, A)
    energy += float(e_area.sum())
    dA_da, dA_db = 0.5 * b @ _R.T, 0.5 * a @ _R
    el = lattice.elements
    for node, sign, vec in ((0, 1, dA_da), (1, -1, dA_da), (3, 1, dA_db), (2, -1, dA_db)):
        np.add.at(f, el[:, node], -sign * dE[:, None] * vec)
    return energy, f


class _Pattern:
    """The sparsity of a lattice's Hessian, fixed by its springs and elements: the CSR structure
    and, for every element entry, its slot in the CSR data (entries of one slot are summed), with
    the springs' constant part already summed. Built once per lattice (`_pattern`); each
    assembly is then a weighted bincount instead of a COO-to-CSR conversion with its sort
    (benchmark case ``lattice-jkr-graded-R90-200x100`` of `fem_vs_lattice.studies.benchmarks.paths`)."""

    def __init__(self, lattice: Lattice):
        self.bonds, self.elements, self.n_atoms = lattice.bonds, lattice.elements, lattice.n_atoms
        n = 2 * lattice.n_atoms
        K = lattice.bond_K[lattice.bond_type - 1]
        i, j = lattice.bonds[:, 0], lattice.bonds[:, 1]
        rows, cols, vals = [], [], []
        for c in (0, 1):
            for p, q, sign in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
                rows.append(2 * p + c)
                cols.append(2 * q + c)
                vals.append(sign * 2.0 * K)
        dofs = (2 * lattice.elements[:, :, None] + np.arange(2)).reshape(-1, 8)
        rows.append(np.repeat(dofs, 8, axis=1).ravel())
        cols.append(np.tile(dofs, (1, 8)).ravel())
        keys, slot = np.unique(np.concatenate(rows).astype(np.int64) * n + np.concatenate(cols),
                               return_inverse=True)
        self.shape, self.nnz = (n, n), len(keys)
        self.indices = (keys % n).astype(np.int32)
        self.indptr = np.concatenate(([0], np.cumsum(np.bincount(keys // n, minlength=n)))).astype(np.int32)
        springs = sum(len(v) for v in vals)
        self.springs = np.bincount(slot[:springs], weights=np.concatenate(vals), minlength=self.nnz)
        self.element_slot = slot[springs:]

    def matrix(self, element_values) -> sp.csr_matrix:
        data = self.springs + np.bincount(self.element_slot, weights=element_values, minlength=self.nnz)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape)


def _pattern(lattice: Lattice) -> _Pattern:
    """The lattice's `_Pattern`, kept on it (rebuilt if its springs or elements were replaced)."""
    pattern = lattice.__dict__.get("_hessian_pattern")
    if (pattern is None or pattern.bonds is not lattice.bonds or pattern.elements is not lattice.elements
            or pattern.n_atoms != lattice.n_atoms):
        pattern = lattice.__dict__["_hessian_pattern"] = _Pattern(lattice)
    return pattern


def stiffness_matrix(lattice: Lattice, x, box_length=None) -> sp.csr_matrix:
    """Sparse (2n, 2n) Hessian of the lattice energy at positions x; dof 2i+c is atom i, axis c.
    The springs' part is constant; the area terms' is assembled into the lattice's fixed pattern
    (`_Pattern`)."""
    # area terms: dA/dx per element as an (e, 8) vector over the dofs of its four atoms
    a, b = _element_vectors(lattice, x, box_length)
    A = 0.5 * np.einsum("ei,ij,ej->e", a, _R, b)
    _, dE, d2E = _area_law(lattice, A)
    dA_da, dA_db = 0.5 * b @ _R.T, 0.5 * a @ _R
    grad = np.zeros((len(A), 4, 2))
    grad[:, 0], grad[:, 1] = dA_da, -dA_da
    grad[:, 3], grad[:, 2] = dA_db, -dA_db
    grad = grad.reshape(-1, 8)
    local = d2E[:, None, None] * grad[:, :, None] * grad[:, None, :] + dE[:, None, None] * _D2A
    return _pattern(lattice).matrix(local.ravel())
