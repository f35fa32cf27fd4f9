"""The contact half-width, defined once for both solvers.

A surface point is in contact where its gap to the indenter (distance to the indenter's particle
line, `adhesion.gap_to_cylinder`) is below the contact edge gap: the gap at which the adhesion
law's traction is most tensile (the inflection point of phi). Beyond it the surfaces are
separating. The equilibrium gap (zero traction) is not used: at pull-off every surface point
under the indenter is in tension, beyond the equilibrium gap, so that definition gives a = 0
exactly where the paper reports a_cr (seen on the lattice at R = 200: a = 0 with the equilibrium
gap, a = 18.3 with the edge gap, Eq. 6 gives 17.5).

The half-width is the largest |x - x_axis| of the contact region, interpolated linearly to the
crossing g = edge gap between the last point in contact and the first point out of it (on each
side), and averaged over the two sides when both exist.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar


def contact_edge_gap(law) -> float:
    """Gap of the most tensile traction of an adhesion law (minimum of traction(g) = -phi')."""
    res = minimize_scalar(lambda g: float(law.traction(g)),
                          bounds=(law.equilibrium_gap, law.rc), method="bounded",
                          options={"xatol": 1e-10})
    return float(res.x)


def contact_half_width(x, gap, edge_gap, x_axis=0.0) -> float:
    """x: current surface x (any order); gap: gap at those points. 0 when nothing touches."""
    x = np.asarray(x, dtype=float) - x_axis
    gap = np.asarray(gap, dtype=float)
    order = np.argsort(x)
    x, gap = x[order], gap[order]
    inside = gap < edge_gap
    if not inside.any():
        return 0.0
    widths = []
    idx = np.flatnonzero(inside)
    for edge, step in ((idx.max(), 1), (idx.min(), -1)):
        nxt = edge + step
        if 0 <= nxt < len(x):
            # linear interpolation of the gap between the last inside and first outside point
            g0, g1 = gap[edge], gap[nxt]
            s = (edge_gap - g0) / (g1 - g0)
            widths.append(abs(x[edge] + s * (x[nxt] - x[edge])))
        else:
            widths.append(abs(x[edge]))
    # a half model (mirror symmetry) only has the side x >= 0
    if x.min() >= 0:
        return widths[0]
    return float(np.mean(widths))


def contact_segments(x, gap, edge_gap) -> list:
    """Contact segments [x_start, x_end] along the surface, ordered along x: maximal runs of
    points with gap below the edge gap, each end interpolated linearly to the crossing
    g = edge gap (as in `contact_half_width`); a run that reaches the end of the points ends
    there. x: current surface x (any order); gap: gap at those points. [] when nothing touches.
    """
    x = np.asarray(x, dtype=float)
    gap = np.asarray(gap, dtype=float)
    order = np.argsort(x)
    x, gap = x[order], gap[order]
    inside = (gap < edge_gap).astype(int)
    change = np.diff(np.concatenate([[0], inside, [0]]))
    starts, ends = np.flatnonzero(change == 1), np.flatnonzero(change == -1) - 1

    def crossing(i, j):   # i inside, j outside neighbour
        if not 0 <= j < len(x):
            return float(x[i])
        s = (edge_gap - gap[i]) / (gap[j] - gap[i])
        return float(x[i] + s * (x[j] - x[i]))

    return [[crossing(a, a - 1), crossing(b, b + 1)] for a, b in zip(starts, ends)]


# readings of a pull-off result (its force jumps and contact segments), for the report and studies
def contact_jumps(r):
    """Jumps where a wrinkle came into or out of contact (the others: the lattice's contact edge
    snapping by a site, steep stretches the smallest step did not resolve)."""
    return [j for j in r["force_jumps"] if j["detached"] is not None or j["attached"] is not None]


def max_contact_half_width(r):
    """Half the largest extent (outer edge to outer edge) of the contact segments along the path
    of result ``r``, or None if nothing touched."""
    spans = [max(b for _, b in segs) - min(a for a, _ in segs) for segs in r["curve"]["contacts"] if segs]
    return 0.5 * max(spans) if spans else None


def still_attached(r):
    """Where the path of result ``r`` ends with the indenter still in contact: the message
    (depth, contact segments, force of its last point), else None. A pull-off is the most tensile
    force of a retraction that let go; one still attached at its end may yet pull harder."""
    curve = r["curve"]
    if not (curve.get("n_contacts") or [0])[-1]:      # a record without contact counts: unknown
        return None
    return (f"retraction ended at depth {curve['depth'][-1]:.4g} with the indenter still attached "
            f"({curve['n_contacts'][-1]} contact segments, force {curve['force'][-1]:.4g}): no pull-off")
