"""Vectorised builders of the paper's square lattice (PHYSICS.md, "The lattice model").

A block of nx x ny square elements of edge r0 = 1; node (i, j) sits at (i, j), rows counted from
the bottom. Every element carries
  * two diagonal springs            K = G_e / 6          (k1 / 2 with k1 = G/3)
  * four edge springs, each shared  K = sum over the elements that share the edge of G_e / 12
    (interior edge: G/6; free or outer edge: G/12; film-substrate edge: (Gf + Gs)/12)
  * one area term (improper), atoms ordered (bottom-left, top-right, top-left, bottom-right),
    the order of the published data files.
LAMMPS's harmonic bond is E = K r^2 with r0 = 0, so K is half the spring constant k.

Bond types are numbered by distinct stiffness; each lattice records the stiffness of every type.
Nothing here knows LAMMPS beyond these conventions.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Material:
    """Shear modulus G and Lame's lambda of one layer (units of the substrate's G)."""

    G: float
    lam: float

    def __post_init__(self):
        if not (np.isfinite(self.G) and self.G > 0):
            raise ValueError(f"shear modulus G must be positive and finite, got {self.G}")
        if not (np.isfinite(self.lam) and self.lam > 0):
            raise ValueError(f"Lame constant lam must be positive and finite, got {self.lam}")


@dataclass
class Lattice:
    """Atoms, springs and area elements of a lattice model, as plain arrays.

    positions: (n, 2) reference coordinates; atom ids are row index + 1.
    bonds: (m, 2) zero-based atom indices; bond_type: (m,) one-based types, bond_K[type-1] = K.
    elements: (e, 4) zero-based atom indices in the published order; element_type: (e,)
    one-based, materials[type-1] is that type's material.
    atom_type: (n,) one-based (1 = solid, 2 = indenter).
    box: ((xlo, xhi), (ylo, yhi)); periodic_x says whether x wraps.
    """

    positions: np.ndarray
    atom_type: np.ndarray
    bonds: np.ndarray
    bond_type: np.ndarray
    bond_K: np.ndarray
    elements: np.ndarray
    element_type: np.ndarray
    materials: tuple
    box: tuple
    periodic_x: bool
    groups: dict = field(default_factory=dict)

    @property
    def n_atoms(self) -> int:
        return len(self.positions)

    @property
    def n_solid_atoms(self) -> int:
        return int(np.count_nonzero(self.atom_type == 1))


def _check_count(name, value, minimum=1):
    if int(value) != value or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return int(value)


def layered_block(nx: int, layer_rows, layer_materials, periodic_x: bool = False) -> Lattice:
    """A block nx elements wide made of horizontal layers stacked from the bottom.

    layer_rows[k] element rows of layer_materials[k]; the improper type of an element is its
    layer index + 1. With periodic_x the right column of nodes is the left one (nx columns of
    nodes, box length nx), which needs nx >= 3 so that no spring joins a node to itself twice.
    """
    nx = _check_count("nx", nx, 3 if periodic_x else 1)
    layer_rows = [_check_count("layer rows", r) for r in layer_rows]
    if len(layer_rows) != len(layer_materials):
        raise ValueError("one material per layer is needed")
    materials = tuple(layer_materials)
    ny = sum(layer_rows)
    ncol = nx if periodic_x else nx + 1

    # nodes, row-major from the bottom: index = j * ncol + i
    jj, ii = np.meshgrid(np.arange(ny + 1), np.arange(ncol), indexing="ij")
    positions = np.column_stack([ii.ravel(), jj.ravel()]).astype(float)

    def node(i, j):
        return j * ncol + (i % ncol if periodic_x else i)

    # elements (i, j) for i < nx, j < ny, with their layer
    ej, ei = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    ei, ej = ei.ravel(), ej.ravel()
    element_layer = np.repeat(np.arange(len(layer_rows)), np.asarray(layer_rows) * nx)
    G_elem = np.array([m.G for m in materials])[element_layer]
    elements = np.column_stack(
        [node(ei, ej), node(ei + 1, ej + 1), node(ei, ej + 1), node(ei + 1, ej)]
    )

    # diagonals: one per element and diagonal, K = G_e / 6
    diag = np.vstack([elements[:, [0, 1]], elements[:, [2, 3]]])
    diag_K = np.concatenate([G_elem, G_elem]) / 6.0

    # edges: accumulate G_e / 12 from every element on the edge, keyed by a unique edge index
    n_h = ncol * (ny + 1)  # horizontal edge (i, j) -> (i+1, j) has key j * ncol + i
    h_key = np.concatenate([ej * ncol + ei, (ej + 1) * ncol + ei])  # bottom, top edge
    v_key = n_h + np.concatenate([ej * ncol + ei, ej * ncol + (ei + 1) % ncol if periodic_x
                                  else ej * ncol + ei + 1])  # left, right edge
    keys = np.concatenate([h_key, v_key])
    edge_K_all = np.zeros(n_h + ncol * ny)
    np.add.at(edge_K_all, keys, np.tile(G_elem, 4) / 12.0)
    used = np.flatnonzero(edge_K_all)
    is_h = used < n_h
    k = np.where(is_h, used, used - n_h)
    ki, kj = k % ncol, k // ncol
    edge_a = kj * ncol + ki
    edge_b = np.where(is_h, node(ki + 1, kj), node(ki, kj + 1))
    edges = np.column_stack([edge_a, edge_b])

    bonds = np.vstack([diag, edges])
    K = np.concatenate([diag_K, edge_K_all[used]])
    # bond types by distinct stiffness; rounding merges sums of floats that differ by round-off,
    # and each type keeps an unrounded representative
    _, first, bond_type = np.unique(np.round(K, 12), return_index=True, return_inverse=True)
    bond_K = K[first]

    lattice = Lattice(
        positions=positions,
        atom_type=np.ones(len(positions), dtype=int),
        bonds=bonds,
        bond_type=bond_type + 1,
        bond_K=bond_K,
        elements=elements,
        element_type=element_layer + 1,
        materials=materials,
        box=((0.0, float(nx)), (0.0, float(ny))),
        periodic_x=periodic_x,
    )
    lattice.groups.update(_edge_groups(positions, nx, ny, periodic_x))
    return lattice


def _edge_groups(positions, nx, ny, periodic_x):
    x, y = positions[:, 0], positions[:, 1]
    groups = {"bottom": np.flatnonzero(y == 0), "top": np.flatnonzero(y == ny)}
    if not periodic_x:
        groups["left"] = np.flatnonzero(x == 0)
        groups["right"] = np.flatnonzero(x == nx)
    return groups


def block(nx: int, ny: int, material: Material, periodic_x: bool = False) -> Lattice:
    """A single-material block of nx x ny elements."""
    return layered_block(nx, [ny], [material], periodic_x)


def bilayer(nx: int, substrate_rows: int, film_rows: int, substrate: Material, film: Material,
            periodic_x: bool = True) -> Lattice:
    """A film of film_rows element rows (type 2) on a substrate of substrate_rows rows (type 1)."""
    return layered_block(nx, [substrate_rows, film_rows], [substrate, film], periodic_x)


def indenter_arc(R: float, center, reach: float, spacing: float = 1.0) -> np.ndarray:
    """Particles spaced `spacing` along the circle of radius R about `center`, lowest point first.

    Only the lower part of the arc within `reach` above its lowest point is kept (the published
    scripts drop everything more than 50 above it); the rest can never touch the solid.
    Returns (n, 2) positions, symmetric about the vertical axis through the center.
    """
    if not R > 0:
        raise ValueError(f"indenter radius R must be positive, got {R}")
    if spacing <= 0 or spacing > R:
        raise ValueError(f"indenter spacing must be in (0, R], got {spacing}")
    reach = min(float(reach), 2.0 * R)
    # angle from the bottom at which the arc rises `reach` above its lowest point
    theta_max = np.arccos(max(-1.0, 1.0 - reach / R))
    dtheta = spacing / R
    k = np.arange(1, int(np.floor(theta_max / dtheta + 1e-12)) + 1)
    theta = np.concatenate([[0.0], k * dtheta, -k * dtheta])
    cx, cy = center
    return np.column_stack([cx + R * np.sin(theta), cy - R * np.cos(theta)])
