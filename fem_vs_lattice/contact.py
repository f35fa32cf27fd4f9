"""The contact half-width, defined once for both solvers.

A surface point is in contact where its gap to the indenter (distance to the indenter's particle
line, `adhesion.gap_to_cylinder`) is below the adhesion law's equilibrium gap, i.e. where the
local normal traction is repulsive. The half-width is the largest |x - x_axis| of the contact
region, interpolated linearly to the crossing g = g_eq between the last point in contact and
the first point out of it (on each side), and averaged over the two sides when both exist.
"""
from __future__ import annotations

import numpy as np


def contact_half_width(x, gap, equilibrium_gap, x_axis=0.0) -> float:
    """x: current surface x (any order); gap: gap at those points. 0 when nothing touches."""
    x = np.asarray(x, dtype=float) - x_axis
    gap = np.asarray(gap, dtype=float)
    order = np.argsort(x)
    x, gap = x[order], gap[order]
    inside = gap < equilibrium_gap
    if not inside.any():
        return 0.0
    widths = []
    idx = np.flatnonzero(inside)
    for edge, step in ((idx.max(), 1), (idx.min(), -1)):
        nxt = edge + step
        if 0 <= nxt < len(x):
            # linear interpolation of the gap between the last inside and first outside point
            g0, g1 = gap[edge], gap[nxt]
            s = (equilibrium_gap - g0) / (g1 - g0)
            widths.append(abs(x[edge] + s * (x[nxt] - x[edge])))
        else:
            widths.append(abs(x[edge]))
    # a half model (mirror symmetry) only has the side x >= 0
    if x.min() >= 0:
        return widths[0]
    return float(np.mean(widths))
