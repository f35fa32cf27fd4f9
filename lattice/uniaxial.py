"""Uniaxial plane-strain stretch of a lattice block (the first scene, a patch test).

Left edge held in x, right edge moved to x = stretch * L and held in x, top and bottom free, the
bottom-left atom pinned in y. The minimiser starts from the volume-preserving guess F = diag(stretch,
1/stretch), so the lateral stretch is found, not imposed. (Starting from y unchanged squeezes the
volume of a nearly incompressible block so hard that CG can wander onto a buckled branch of a
compressed block: seen at stretch 0.7 on a 10 x 10 block.)
"""
from __future__ import annotations

import time

import numpy as np

from .builders import Material, block
from .engine import DEFAULT_FORCE_TOLERANCE, LatticeSession


def _element_count(name, value):
    if value != int(value) or value < 1:
        raise ValueError(f"{name} must be a whole number of lattice spacings >= 1, got {value}")
    return int(value)


def stretch_block(G, lam, L, H, stretch, force_tolerance=DEFAULT_FORCE_TOLERANCE,
                  min_style="cg"):
    """Returns dict(stretch, lateral_stretch, nominal_stress, atoms, force_evaluations,
    departure_from_affine, surface_overlaps, ...).

    nominal_stress is the x force on the right edge per unit reference height (units of G r0
    per r0, i.e. the first Piola stress P_xx).
    """
    nx, ny = _element_count("L", L), _element_count("H", H)
    if not stretch > 0:
        raise ValueError(f"stretch must be positive, got {stretch}")
    lattice = block(nx, ny, Material(G, lam))
    start = time.perf_counter()
    with LatticeSession(lattice, min_style=min_style, force_tolerance=force_tolerance) as s:
        s.define_group("pin", [1])  # bottom-left atom
        right = s.hold("right", x=True, y=False)
        s.hold("left", x=True, y=False)
        s.hold("pin", x=False, y=True)
        x0 = lattice.positions
        s.set_positions(np.column_stack([x0[:, 0] * stretch, x0[:, 1] / stretch]))
        stats = s.minimize()
        x = s.positions()
        fx_right = s.held_force(right)[0]
    top, bottom = lattice.groups["top"], lattice.groups["bottom"]
    lateral = (x[top, 1].mean() - x[bottom, 1].mean()) / ny
    affine = np.column_stack([x0[:, 0] * stretch, x0[:, 1] * lateral])
    affine += x[bottom].mean(axis=0) - affine[bottom].mean(axis=0)
    return {
        "stretch": float(stretch),
        "lateral_stretch": float(lateral),
        # the solid pulls the right edge back: the applied (nominal) force is minus that
        "nominal_stress": float(-fx_right / ny),
        "atoms": lattice.n_atoms,
        "force_evaluations": stats.force_evaluations,
        "iterations": stats.iterations,
        "max_force": stats.max_force,
        # the homogeneous state's checks: largest distance of an atom from the affine map of the
        # measured stretches, and whether a free surface overlaps itself (its atoms, in reference
        # order, no longer increasing in x: the block folded)
        "departure_from_affine": float(np.max(np.linalg.norm(x - affine, axis=1))),
        "surface_overlaps": bool(any(np.any(np.diff(x[row[np.argsort(x0[row, 0])], 0]) <= 0)
                                     for row in (top, bottom))),
        "solve_time_s": time.perf_counter() - start,
    }
