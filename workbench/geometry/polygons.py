"""What makes a list of vertices unusable as a polygonal domain, found before meshing."""

from __future__ import annotations

import numpy as np


def _orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Sign of the turn p -> q -> r (broadcasting over leading axes)."""
    return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                   - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))


def _first_crossing(a: np.ndarray, b: np.ndarray, tol: float,
                    budget: int = 1 << 21) -> tuple[int, int] | None:
    """The first pair (p, q), p < q, of non-adjacent edges a[k] -> b[k] that cross or touch."""
    n = len(a)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.argsort(lo[:, 0], kind="stable")
    xs = lo[order, 0]
    # candidates of the edge at sorted place s: the later places whose xmin <= its xmax
    stop = np.searchsorted(xs, hi[order, 0] + tol, side="right")
    counts = np.maximum(stop - np.arange(n) - 1, 0)
    ends = np.cumsum(counts)
    best, first = None, 0
    while first < n:
        base = ends[first - 1] if first else 0
        last = max(int(np.searchsorted(ends, base + budget, side="right")), first + 1)
        place = np.arange(first, min(last, n))
        c = counts[place]
        rep = np.repeat(place, c)
        offset = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c) + 1
        i, j = order[rep], order[rep + offset]
        p, q = np.minimum(i, j), np.maximum(i, j)
        gap = q - p
        keep = (gap > 1) & (gap != n - 1) & np.all((lo[p] <= hi[q] + tol)
                                                   & (lo[q] <= hi[p] + tol), axis=1)
        p, q = p[keep], q[keep]
        A, B, C, D = a[p], b[p], a[q], b[q]
        # collinear pairs pass the orientation test too: their boxes overlap (above)
        crosses = (_orient(A, B, C) * _orient(A, B, D) <= 0) & \
            (_orient(C, D, A) * _orient(C, D, B) <= 0)
        if crosses.any():
            k = np.lexsort((q[crosses], p[crosses]))[0]
            hit = (int(p[crosses][k]), int(q[crosses][k]))
            best = hit if best is None else min(best, hit)
        first = last
    return best


def polygon_problem(vertices, rel_tol: float = 1e-12) -> str | None:
    """Why the closed polygon through ``vertices`` is not a simple polygon with area, or None.

    Checks, in this order: repeated vertices, all vertices on one line, edges that cross or
    touch another edge (self-intersection), zero area, and consecutive collinear edges (a
    vertex that is not a corner, or an edge folding back). Near vertices by a k-d tree and
    edge pairs by sweep and prune over x (only pairs whose x ranges overlap are tested), so
    that a polygon of 10^4 or 10^5 vertices costs O(n log n) plus the overlapping pairs.
    """
    from scipy.spatial import cKDTree

    v = np.asarray(vertices, dtype=float)
    n = len(v)
    tol = rel_tol * (float(np.abs(v).max()) or 1.0)
    pairs = cKDTree(v).query_pairs(tol, output_type="ndarray")
    if len(pairs):
        i, j = map(int, pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))[0]])
        return (f"vertex {j} {v[j].tolist()} repeats vertex {i}; every vertex must "
                "be distinct")
    sv = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)
    if sv[1] <= rel_tol * max(sv[0], tol):
        return "the polygon has zero area (its vertices lie on one line)"
    a, b = v, np.roll(v, -1, axis=0)                 # edge k: a[k] -> b[k]
    hit = _first_crossing(a, b, tol)
    if hit is not None:
        p, q = hit
        return (f"edge {p} ({v[p].tolist()} to {v[(p + 1) % n].tolist()}) crosses edge {q} "
                f"({v[q].tolist()} to {v[(q + 1) % n].tolist()}); the polygon must not "
                "intersect itself")
    area = 0.5 * float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    if abs(area) <= rel_tol * max(sv[0], tol) ** 2:
        return "the polygon has zero area"
    e = b - a
    prev = np.roll(e, 1, axis=0)                     # edge ending at vertex k
    cross = prev[:, 0] * e[:, 1] - prev[:, 1] * e[:, 0]
    flat = np.flatnonzero(np.abs(cross) <= rel_tol * np.linalg.norm(e, axis=1)
                          * np.linalg.norm(prev, axis=1))
    if len(flat):
        m = int(flat[0])
        return (f"vertex {m} {v[m].tolist()} lies on the line through its neighbours "
                "(collinear edges); remove it")
    return None
