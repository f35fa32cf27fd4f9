"""What is read off a followed path, in one place for both solvers: contact segments, the
detachment rule, the pull-off point and the parabola refinement of a force minimum (the record
of an indentation path is `fem_vs_lattice.paths.indentation.indentation_record`)."""
from __future__ import annotations

import numpy as np

__all__ = ["count_runs", "parabola_vertex", "detached", "pull_off_index", "DETACHED_FRACTION"]

#: Pulled off: after a jump on retraction, |P| below this fraction of the most tensile force of
#: the retraction and the adhesion energy below this fraction of its largest magnitude along the
#: path. The energy test is there for a wrinkled surface: after one wrinkle lets go, the force of
#: the wrinkles still attached can pass through zero on its way to tension while most of the
#: adhesion energy is still there; after a true pull-off nearly none of it is.
DETACHED_FRACTION = 0.05


def count_runs(mask) -> int:
    """Number of maximal runs of True in a boolean sequence (the contact segments of a surface:
    ``count_runs(gap < contact_edge_gap)``)."""
    mask = np.asarray(mask, dtype=bool)
    return int(mask[0]) + int(np.count_nonzero(mask[1:] & ~mask[:-1])) if mask.size else 0


def parabola_vertex(x, y):
    """The abscissa of the vertex of the parabola through three points whose middle one is the
    lowest, if it is a minimum strictly inside them and not within 1e-3 of their span from one
    of them; None otherwise."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    c2, c1, _ = np.polyfit(x, y, 2)
    if c2 <= 0:
        return None
    vertex = -c1 / (2 * c2)
    if not (x.min() < vertex < x.max()) or np.min(np.abs(x - vertex)) < 1e-3 * np.ptp(x):
        return None
    return float(vertex)


def detached(points, phase="retraction") -> bool:
    """The indenter has pulled off on ``phase`` (see :data:`DETACHED_FRACTION`), or, for a path
    that started out of contact (no contact segment), is out of reach again: the smallest gap
    of the surface (measure ``min_gap``) back at the start's."""
    on = [p for p in points if p.phase == phase]
    start = points[0].equilibrium.measures
    if on and start.get("contact_segments") == 0 and start.get("min_gap") is not None \
            and on[-1].equilibrium.measures.get("min_gap", -np.inf) >= start["min_gap"]:
        return True
    if not any(p.jump for p in on):
        return False
    most_tensile = min(p.force for p in on)
    if abs(on[-1].force) >= DETACHED_FRACTION * abs(most_tensile):
        return False
    energies = [abs(p.equilibrium.measures.get("adhesion_energy", 0.0)) for p in points]
    return abs(on[-1].equilibrium.measures.get("adhesion_energy", 0.0)) <= DETACHED_FRACTION * max(energies)


def pull_off_index(force, phase, name="retraction") -> int:
    """Pull-off: the index of the most tensile (most negative) force of the points whose phase
    is ``name``."""
    force = np.asarray(force, dtype=float)
    on = np.flatnonzero(np.asarray(phase) == name)
    if len(on) == 0:
        raise ValueError(f"no {name} points: pull-off is undefined")
    return int(on[np.argmin(force[on])])
