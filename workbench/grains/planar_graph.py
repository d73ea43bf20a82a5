"""The planar subgraph the loops are built on (docs/theory.md §2).

Contacts carry force whatever the geometry, so the network keeps every contact for z, the
forces and the contact fabric. Loops, though, are the faces of a planar graph: where branch
lines cross (sticky grains with large overlaps, a projection of a thick layer) or one grain
pair touches twice (two clumps), the loops are built on a planar subgraph: one contact per
grain pair, and of every pair of crossing branch lines the longer is left out. What was left
out of the loops is reported (a warning with the grains' own ids), not dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.geometry.periodic import NeighbourSearch, PeriodicBox, minimum_image


def find_crossings(p: np.ndarray, b: np.ndarray, i: np.ndarray, j: np.ndarray,
                   box: PeriodicBox | None = None, eps: float = 1e-9) -> np.ndarray:
    """Pairs (K, 2) of segments ``p + s b`` (0 < s < 1) that cross properly and share no
    end grain, sorted. Candidates come from a KD-tree on the midpoints: two crossing segments
    have midpoints closer than the mean of their lengths, so pairs closer than twice the
    median length are tested, and each of the few longer segments against the midpoints
    within its own reach; the test is O(M) for short segments."""
    m = len(p)
    if m < 2:
        return np.zeros((0, 2), np.int64)
    mid = p + 0.5 * b
    length = np.hypot(b[:, 0], b[:, 1])
    lmax = float(length.max())
    q = min(lmax, 2.0 * float(np.median(length)))
    search = NeighbourSearch(mid, box, lmax)
    cand = search.pairs(q)
    long = np.flatnonzero(length > q)
    if len(long):
        near = search.ball(mid[long], 0.5 * (length[long] + lmax))
        c = np.concatenate([np.asarray(n, np.int64) for n in near])
        a = np.repeat(long, [len(n) for n in near])
        extra = np.stack([np.minimum(a, c), np.maximum(a, c)], 1)[a != c]
        cand = np.concatenate([cand, extra])
    key = np.sort(cand[:, 0] * m + cand[:, 1])
    key = key[np.concatenate([[True], key[1:] != key[:-1]])] if len(key) else key
    cand = np.stack([key // m, key % m], 1)
    if len(cand) == 0:
        return np.zeros((0, 2), np.int64)
    a, c = cand[:, 0], cand[:, 1]
    shared = (i[a] == i[c]) | (i[a] == j[c]) | (j[a] == i[c]) | (j[a] == j[c])
    a, c = a[~shared], c[~shared]
    # put segment c in the image nearest to segment a
    q = mid[a] + minimum_image(mid[c] - mid[a], box) - 0.5 * b[c]
    r, s = b[a], b[c]
    qp = q - p[a]
    den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    ok = np.abs(den) > 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / den
        u = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / den
    hit = ok & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)
    return np.stack([a[hit], c[hit]], 1)


@dataclass(frozen=True)
class LoopGraph:
    """Which contacts (indices into the grain–grain contact list) bound the loops."""

    keep: np.ndarray          # (M,) bool: in the planar subgraph
    repeats: np.ndarray       # indices of second contacts of one grain pair
    crossings: np.ndarray     # (K, 2) contact pairs whose branch lines cross
    crossing_out: np.ndarray  # indices left out for a crossing

    @property
    def left_out(self) -> int:
        return int((~self.keep).sum())


def loop_graph(c: np.ndarray, gi: np.ndarray, gj: np.ndarray, b: np.ndarray,
               box: PeriodicBox | None, mode: str = "drop") -> LoopGraph:
    """The planar subgraph of the contacts (gi, gj) with branch vectors b: the first contact
    of each grain pair, less the longer branch line of every crossing pair. ``mode = "error"``
    raises ValueError (with the first crossing pair) instead of leaving crossings out."""
    n = int(max(gi.max(initial=-1), gj.max(initial=-1))) + 1
    m = len(gi)
    keep = np.zeros(m, bool)
    key = np.minimum(gi, gj) * max(n, 1) + np.maximum(gi, gj)
    _, first = np.unique(key, return_index=True)
    keep[first] = True
    repeats = np.flatnonzero(~keep)
    idx = np.sort(first)
    cross = find_crossings(c[gi[idx]], b[idx], gi[idx], gj[idx], box)
    cross_orig = idx[cross] if len(cross) else np.zeros((0, 2), np.int64)
    out = np.zeros(0, np.int64)
    if len(cross):
        if mode == "error":
            raise ValueError(cross_orig[0])
        blen = np.hypot(b[:, 0], b[:, 1])
        la, lc = blen[cross_orig[:, 0]], blen[cross_orig[:, 1]]
        out = np.unique(np.where(la >= lc, cross_orig[:, 0], cross_orig[:, 1]))
        keep[out] = False
    return LoopGraph(keep=keep, repeats=repeats, crossings=cross_orig, crossing_out=out)
