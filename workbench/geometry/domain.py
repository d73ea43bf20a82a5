"""Domains Ω and their boundaries as named parts made of straight and circular pieces.

The boundary is what loads act on (docs/theory.md §5): each piece knows its points, unit tangent
(counter-clockwise walk, domain on the left) and length, and can locate a point on itself, so
tractions can be integrated along arc length exactly, whatever the backend's mesh.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


class Piece(ABC):
    """A smooth stretch of boundary, parametrised by u in [0, 1] at constant speed."""

    part: str

    @property
    @abstractmethod
    def length(self) -> float: ...

    @abstractmethod
    def point(self, u: np.ndarray) -> np.ndarray:
        """Points (N, 2) at parameters u (N,)."""

    @abstractmethod
    def tangent(self, u: np.ndarray) -> np.ndarray:
        """Unit tangents (N, 2) of the counter-clockwise walk."""

    @abstractmethod
    def locate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parameter u of the nearest point of the piece, and the distance to it."""

    def vertices(self, arc_points: int) -> np.ndarray:
        """Polygon vertices from the start of the piece, up to (not including) its end."""
        return self.point(np.linspace(0.0, 1.0, arc_points, endpoint=False))

    def normal(self, u: np.ndarray) -> np.ndarray:
        """Outward unit normals n = (τ_y, -τ_x) (docs/theory.md §5)."""
        t = self.tangent(u)
        return np.stack([t[:, 1], -t[:, 0]], axis=1)


@dataclass(frozen=True)
class Segment(Piece):
    start: tuple[float, float]
    end: tuple[float, float]
    part: str = "boundary"

    @property
    def length(self) -> float:
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))

    def point(self, u):
        u = np.asarray(u, dtype=float)[:, None]
        return np.asarray(self.start) * (1 - u) + np.asarray(self.end) * u

    def tangent(self, u):
        d = (np.asarray(self.end) - np.asarray(self.start)) / self.length
        return np.broadcast_to(d, (np.size(u), 2)).copy()

    def vertices(self, arc_points: int) -> np.ndarray:
        return np.asarray([self.start], dtype=float)

    def locate(self, points):
        p0 = np.asarray(self.start)
        d = np.asarray(self.end) - p0
        u = np.clip(((points - p0) @ d) / (d @ d), 0.0, 1.0)
        return u, np.linalg.norm(points - self.point(u), axis=1)


@dataclass(frozen=True)
class Arc(Piece):
    """A circular arc from angle a0 to a1 (a1 > a0 counter-clockwise, a1 < a0 clockwise)."""

    center: tuple[float, float]
    radius: float
    a0: float
    a1: float
    part: str = "boundary"

    @property
    def length(self) -> float:
        return abs(self.a1 - self.a0) * self.radius

    def angle(self, u):
        return self.a0 + (self.a1 - self.a0) * np.asarray(u, dtype=float)

    def point(self, u):
        a = self.angle(u)
        return np.stack([self.center[0] + self.radius * np.cos(a),
                         self.center[1] + self.radius * np.sin(a)], axis=1)

    def tangent(self, u):
        a = self.angle(u)
        s = np.sign(self.a1 - self.a0)
        return np.stack([-s * np.sin(a), s * np.cos(a)], axis=1)

    def locate(self, points):
        rel = points - np.asarray(self.center)
        a = np.arctan2(rel[:, 1], rel[:, 0])
        lo, hi = sorted((self.a0, self.a1))
        a = lo + np.mod(a - lo, 2 * np.pi)  # into [lo, lo + 2π)
        # beyond the arc's end: clip to whichever end is nearer in angle
        past = a > hi
        a = np.where(past & (a - hi > lo + 2 * np.pi - a), lo, np.minimum(a, hi))
        u = (a - self.a0) / (self.a1 - self.a0)
        return u, np.linalg.norm(points - self.point(u), axis=1)


@dataclass(frozen=True)
class Domain:
    """A 2D domain: its shape parameters and its boundary loops (outer first, CCW)."""

    shape: str
    params: dict
    loops: tuple[tuple[Piece, ...], ...]
    holes: tuple[tuple[float, float], ...] = field(default=())

    @property
    def pieces(self) -> tuple[Piece, ...]:
        return tuple(p for loop in self.loops for p in loop)

    @property
    def loop_index(self) -> np.ndarray:
        """For each piece (in ``pieces`` order), the index of its boundary loop."""
        return np.concatenate([np.full(len(loop), k) for k, loop in enumerate(self.loops)])

    @property
    def curved_parts(self) -> set[str]:
        """Parts made of arcs (where tractions may use the polar angle theta)."""
        return {p.part for p in self.pieces if isinstance(p, Arc)}

    @property
    def parts(self) -> list[str]:
        names: list[str] = []
        for p in self.pieces:
            if p.part not in names:
                names.append(p.part)
        return names

    def boundary_points(self, per_piece: int = 200) -> np.ndarray:
        u = np.linspace(0.0, 1.0, per_piece)
        pieces = self.pieces
        out = np.empty((len(pieces), per_piece, 2))
        seg = np.array([isinstance(p, Segment) for p in pieces], dtype=bool)
        if seg.any():   # straight pieces at once: a polygon may have many thousand
            a = np.array([p.start for p, s in zip(pieces, seg, strict=True) if s], dtype=float)
            b = np.array([p.end for p, s in zip(pieces, seg, strict=True) if s], dtype=float)
            out[seg] = a[:, None, :] * (1 - u)[None, :, None] + b[:, None, :] * u[None, :, None]
        for k in np.flatnonzero(~seg):
            out[k] = pieces[k].point(u)
        return out.reshape(-1, 2)

    @cached_property
    def bbox(self) -> tuple[float, float, float, float]:
        pts = np.concatenate([self.outline(k, 200) for k in range(len(self.loops))])
        return tuple(float(v) for v in (*pts.min(axis=0), *pts.max(axis=0)))

    @cached_property
    def diameter(self) -> float:
        """Domain scale L: the largest distance between two points of Ω (docs/theory.md §6);
        for a polygon the hull's diameter by rotating calipers (O(n log n) in its vertices)."""
        if self.shape == "rectangle":
            x0, y0, x1, y1 = self.params["bounds"]
            return float(np.hypot(x1 - x0, y1 - y0))
        if self.shape in ("disk", "annulus"):
            return 2.0 * float(self.params.get("radius", self.params.get("outer")))
        return hull_diameter(self.outline(0))

    def outline(self, loop: int, arc_points: int = 256) -> np.ndarray:
        """The loop as a closed polygon (vertices; arcs sampled finely)."""
        key = (loop, arc_points)
        cache = self.__dict__.setdefault("_outlines", {})
        if key not in cache:
            pieces = self.loops[loop]
            if all(isinstance(p, Segment) for p in pieces):
                cache[key] = np.array([p.start for p in pieces], dtype=float)
            else:
                cache[key] = np.concatenate([p.vertices(arc_points) for p in pieces])
            cache[key].setflags(write=False)
        return cache[key]

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True for points inside Ω (boundary included up to round-off)."""
        inside = _inside_polygon(points, self.outline(0))
        for k in range(1, len(self.loops)):
            inside &= ~_inside_polygon(points, self.outline(k))
        return inside

    def locate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest boundary piece index, its parameter u, and the distance, for each point."""
        pieces = self.pieces
        us = np.empty((len(pieces), len(points)))
        ds = np.empty_like(us)
        for k, piece in enumerate(pieces):
            us[k], ds[k] = piece.locate(points)
        best = np.argmin(ds, axis=0)
        cols = np.arange(len(points))
        return best, us[best, cols], ds[best, cols]


def hull_diameter(points: np.ndarray) -> float:
    """The largest distance between two of the points: the convex hull's antipodal pairs by
    rotating calipers (O(n log n) for the hull, O(h) after)."""
    from scipy.spatial import ConvexHull, QhullError

    pts = np.asarray(points, dtype=float)
    try:
        hull = pts[ConvexHull(pts).vertices]   # counter-clockwise
    except (QhullError, ValueError):   # collinear or too few points: the extreme pair
        d = pts - pts.mean(axis=0)
        axis = np.linalg.svd(d, full_matrices=False)[2][0]
        t = d @ axis
        return float(np.linalg.norm(pts[np.argmax(t)] - pts[np.argmin(t)]))
    h, xy = len(hull), hull.tolist()   # plain floats: the walk below is scalar

    def area2(i, j, k):   # twice the triangle's area
        (ax, ay), (bx, by), (cx, cy) = xy[i % h], xy[j % h], xy[k % h]
        return abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))

    best, j = 0.0, 1
    for i in range(h):   # the edge (i, i+1) and its farthest vertex j advance together
        while area2(i, i + 1, j + 1) > area2(i, i + 1, j):
            j += 1
        for a in (i, i + 1):
            (ax, ay), (bx, by) = xy[a % h], xy[j % h]
            best = max(best, (ax - bx) ** 2 + (ay - by) ** 2)
    return float(np.sqrt(best))


def _inside_polygon(points: np.ndarray, poly: np.ndarray, budget: int = 1 << 22) -> np.ndarray:
    """Even-odd ray casting: each edge is tested only against the points within its span in
    y (sorted points, searchsorted), in batches of at most ``budget`` pairs, so that a
    polygon of many thousand vertices costs the crossings, not points × edges."""
    points = np.asarray(points, dtype=float)
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=bool)
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    order = np.argsort(points[:, 1], kind="stable")
    ys = points[order, 1]
    # (y0 > y) != (y1 > y)  <=>  min(y0, y1) <= y < max(y0, y1)
    start = np.searchsorted(ys, np.minimum(y0, y1), side="left")
    counts = np.searchsorted(ys, np.maximum(y0, y1), side="left") - start
    edges = np.flatnonzero(counts > 0)
    crossings = np.zeros(n, dtype=np.int64)
    ends = np.cumsum(counts[edges])
    first = 0
    while first < len(edges):
        last = int(np.searchsorted(ends, (ends[first - 1] if first else 0) + budget,
                                   side="right"))
        last = max(last, first + 1)
        e = edges[first:last]
        c = counts[e]
        rep = np.repeat(e, c)
        offset = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        p = order[start[rep] + offset]
        x, y = points[p, 0], points[p, 1]
        cross = x < (x1[rep] - x0[rep]) * (y - y0[rep]) / (y1[rep] - y0[rep]) + x0[rep]
        crossings += np.bincount(p[cross], minlength=n)
        first = last
    return (crossings % 2) == 1


def rectangle(bounds) -> Domain:
    x0, y0, x1, y1 = map(float, bounds)
    pieces = (
        Segment((x0, y0), (x1, y0), "bottom"),
        Segment((x1, y0), (x1, y1), "right"),
        Segment((x1, y1), (x0, y1), "top"),
        Segment((x0, y1), (x0, y0), "left"),
    )
    return Domain("rectangle", {"bounds": [x0, y0, x1, y1]}, (pieces,))


def polygon(vertices) -> Domain:
    v = [tuple(map(float, p)) for p in vertices]
    pieces = tuple(Segment(v[k], v[(k + 1) % len(v)], f"edge{k}") for k in range(len(v)))
    return Domain("polygon", {"vertices": [list(p) for p in v]}, (pieces,))


def disk(center, radius) -> Domain:
    c = tuple(map(float, center))
    arc = Arc(c, float(radius), 0.0, 2 * np.pi, "boundary")
    return Domain("disk", {"center": list(c), "radius": float(radius)}, ((arc,),))


def annulus(center, inner, outer) -> Domain:
    c = tuple(map(float, center))
    outer_arc = Arc(c, float(outer), 0.0, 2 * np.pi, "outer")
    inner_arc = Arc(c, float(inner), 2 * np.pi, 0.0, "inner")  # clockwise: domain on the left
    return Domain("annulus", {"center": list(c), "inner": float(inner), "outer": float(outer)},
                  ((outer_arc,), (inner_arc,)), holes=(c,))


def polygon_area(vertices) -> float:
    v = np.asarray(vertices, dtype=float)
    return 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))


def domain_from_edges(points: np.ndarray, edges: np.ndarray, tags: list, names: dict,
                      file: str) -> Domain:
    """A domain from undirected boundary edges (vertex pairs) of a mesh: chained into loops,
    the largest the outer boundary (counter-clockwise), the others holes (clockwise); each
    edge a Segment named by its tag (``names``: tag -> part name; "boundary" otherwise)."""
    from workbench.errors import CaseError

    pts = np.asarray(points, dtype=float)[:, :2]
    if len(edges) == 0:
        raise CaseError(f"domain file {file!r} has no boundary edges (line cells or "
                        "triangles)", key="domain.file")
    nodes, degree = np.unique(np.asarray(edges).ravel(), return_counts=True)
    if np.any(degree != 2):
        k = int(np.argmax(degree != 2))
        x, y = pts[nodes[k]]
        why = ("ends a boundary curve that does not close" if degree[k] == 1 else
               f"joins {degree[k]} boundary edges")
        raise CaseError(f"domain file {file!r}: the boundary is not a set of closed curves: "
                        f"the point ({x:.6g}, {y:.6g}) {why}", key="domain.file")
    loops = []
    for loop_edges in _chain(edges):
        idx = np.array([edges[k][0] if fwd else edges[k][1] for k, fwd in loop_edges])
        loops.append((idx, [tags[k] for k, _ in loop_edges]))
    areas = [polygon_area(pts[idx]) for idx, _ in loops]
    order = np.argsort(np.abs(areas))[::-1]
    outer = pts[loops[order[0]][0]]
    for k in order[1:]:   # a hole is inside the outer boundary (not beside it: two domains)
        inside = _inside_polygon(pts[loops[k][0]], outer)
        if not inside.all():
            x, y = pts[loops[k][0][int(np.argmin(inside))]]
            raise CaseError(f"domain file {file!r}: a boundary loop through ({x:.6g}, {y:.6g}) "
                            "lies outside the outer boundary; a domain is one region, its "
                            "other loops holes inside it", key="domain.file")
    out = []
    for rank, k in enumerate(order):
        idx, ltags = loops[k]
        ccw = areas[k] > 0
        if (rank == 0) != ccw:  # outer CCW, holes CW
            idx, ltags = idx[::-1], ltags[::-1]
            idx = np.roll(idx, 1)
        nxt = np.roll(idx, -1)
        out.append(tuple(Segment(tuple(pts[a]), tuple(pts[b]), names.get(t, "boundary")
                                 if t is not None else "boundary")
                         for a, b, t in zip(idx, nxt, ltags, strict=True)))
    return Domain("file", {"file": file}, tuple(out))


def _chain(edges: np.ndarray) -> list[list[tuple[int, bool]]]:
    """Chain undirected edges into closed loops: lists of (edge index, forward?)."""
    from collections import defaultdict

    at = defaultdict(list)
    for k, (a, b) in enumerate(edges):
        at[int(a)].append(k)
        at[int(b)].append(k)
    used = np.zeros(len(edges), dtype=bool)
    loops = []
    for start in range(len(edges)):
        if used[start]:
            continue
        loop, k, node = [], start, int(edges[start][1])
        used[k] = True
        loop.append((k, True))
        while node != int(edges[start][0]):
            nxt = [e for e in at[node] if not used[e]]
            if not nxt:
                break
            k = nxt[0]
            used[k] = True
            fwd = int(edges[k][0]) == node
            loop.append((k, fwd))
            node = int(edges[k][1]) if fwd else int(edges[k][0])
        loops.append(loop)
    return loops
