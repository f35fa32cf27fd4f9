"""Fill-reducing ordering for the sparse direct solver: geometric nested dissection.

SuperLU's built-in orderings (COLAMD, minimum degree on A^T + A) are local greedy heuristics;
on 2D finite-element meshes nested dissection gives comparable fill but much better supernodes
(faster factorisation, measured in reports/fem-timing.md) and, being computed from the
unknowns' positions once per matrix pattern, costs little.

Recursively: cut the unknowns' bounding box across its longer side at the grid line nearest the
median; the unknowns on that line, plus any left unknown still coupled to the right, form the
separator; order left part, right part, separator last.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["nested_dissection"]


def nested_dissection(A, xy, leaf_size=64):
    """Permutation (array of indices) ordering the symmetric graph of ``A`` (n x n) by
    geometric nested dissection; ``xy`` (n x 2) are the positions of the unknowns."""
    A = sp.csr_matrix(A)
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    G = (abs(A) + abs(A.T)).tocsr()
    xy = np.asarray(xy, dtype=float)
    scale = float(np.ptp(xy, axis=0).max()) or 1.0
    in_right = np.zeros(n, dtype=bool)
    out = []
    stack = [("split", np.arange(n))]
    while stack:                   # explicit stack: left, right, then separator (post-order)
        kind, idx = stack.pop()
        if kind == "emit":
            out.append(idx)
            continue
        if len(idx) <= leaf_size:
            out.append(idx)
            continue
        pts = xy[idx]
        ax = int(np.argmax(np.ptp(pts, axis=0)))
        coord = pts[:, ax]
        med = np.median(coord)
        vals, counts = np.unique(np.round(coord / scale, 9) * scale, return_counts=True)
        near = np.argsort(np.abs(vals - med))[:7]
        cut = vals[near[np.argmax(counts[near])]]
        on = np.abs(coord - cut) <= 1e-8 * scale
        left_mask, right_mask = (coord < cut) & ~on, (coord > cut) & ~on
        if not left_mask.any() or not right_mask.any():
            out.append(idx)
            continue
        left, right, sep = idx[left_mask], idx[right_mask], idx[on]
        in_right[right] = True
        sub = G[left]
        rows = np.repeat(np.arange(len(left)), np.diff(sub.indptr))
        touching = np.unique(rows[in_right[sub.indices]])
        in_right[right] = False
        if len(touching):
            sep = np.concatenate([sep, left[touching]])
            keep = np.ones(len(left), dtype=bool)
            keep[touching] = False
            left = left[keep]
        # pushed in reverse: left is processed (emitted) first, the separator last
        stack.append(("emit", sep))
        stack.append(("split", right))
        stack.append(("split", left))
    perm = np.concatenate(out)
    assert len(perm) == n
    return perm
