"""Periodic boxes: minimum images and neighbour search that honour periodic axes.

A packing from a periodic simulation lives on a torus along its periodic axes. Every
separation between grains, contacts, loops or evaluation points is then a minimum image,
and every neighbour search wraps. This module is the one place that knows how.

A sheared (tilted) cell, LAMMPS' triclinic box with tilt factor xy, is the torus of the
lattice a = (L_x, 0), b = (xy, L_y): the image across the top is shifted by xy along x. Its
rectangle [lo, lo + L) is still a fundamental domain (points wrap along b first, then along
a), and a separation's minimum image removes b by its y component, then a by its x component
(LAMMPS' own rule, exact for separations shorter than half the cell). The neighbour search
runs on the affine image x' = x - (xy / L_y) (y - lo_y), an ordinary torus, with the radius
enlarged by the shear's stretch and the true minimum-image distances checked afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PeriodicBox:
    """The box ``lo`` + [0, L) with side lengths ``lengths``: inf along non-periodic axes;
    ``tilt`` the shift xy of the image across the top (y must then be periodic)."""

    lo: np.ndarray
    lengths: np.ndarray
    tilt: float = 0.0

    @classmethod
    def from_box(cls, box, periodic, tilt: float = 0.0) -> PeriodicBox | None:
        """The periodic box of ``box`` = (xmin, ymin, xmax, ymax), or None if no axis wraps."""
        if box is None or not any(periodic):
            return None
        lo = np.array(box[:2], dtype=float)
        L = np.array([box[2] - box[0], box[3] - box[1]], dtype=float)
        per = np.asarray(periodic, dtype=bool)
        if tilt and not per[1]:
            raise ValueError("a tilted box needs a periodic y axis")
        return cls(lo, np.where(per, L, np.inf), float(tilt))

    @property
    def shear(self) -> float:
        """xy / L_y: the shear of the cell (0 for an orthogonal box)."""
        return self.tilt / self.lengths[1] if self.tilt else 0.0

    @property
    def periodic(self) -> np.ndarray:
        return np.isfinite(self.lengths)

    @property
    def min_length(self) -> float:
        """The shortest periodic side."""
        return float(self.lengths[self.periodic].min())

    def image(self, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minimum-image components of separations (dx, dy) (any broadcastable shapes)."""
        lx, ly = self.lengths
        if np.isfinite(ly):
            n = np.round(dy / ly)
            dy = dy - n * ly
            if self.tilt:
                dx = dx - n * self.tilt
        if np.isfinite(lx):
            dx = dx - lx * np.round(dx / lx)
        return dx, dy

    def minimum_image(self, d: np.ndarray) -> np.ndarray:
        """Minimum-image vectors of separations d (..., 2)."""
        d = np.asarray(d, dtype=float)
        return np.stack(self.image(d[..., 0], d[..., 1]), axis=-1)

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """Points mapped into the box along periodic axes (others unchanged): along b = (xy,
        L_y) first, then along a = (L_x, 0)."""
        x = np.asarray(x, dtype=float)
        px, py = x[..., 0] - self.lo[0], x[..., 1] - self.lo[1]
        lx, ly = self.lengths
        if np.isfinite(ly):
            n = np.floor(py / ly)
            py = py - n * ly
            py = np.where(py >= ly, 0.0, py)
            if self.tilt:
                px = px - n * self.tilt
        if np.isfinite(lx):
            px = np.mod(px, lx)
            px = np.where(px >= lx, 0.0, px)
        return np.stack([self.lo[0] + px, self.lo[1] + py], axis=-1)

    def untilted(self, x: np.ndarray) -> np.ndarray:
        """The affine image x' = x - (xy / L_y)(y - lo_y): the cell on an ordinary torus."""
        x = np.asarray(x, dtype=float)
        if not self.tilt:
            return x
        return np.stack([x[..., 0] - self.shear * (x[..., 1] - self.lo[1]), x[..., 1]], -1)

    @property
    def stretch(self) -> float:
        """The largest factor by which :meth:`untilted` lengthens a vector."""
        g = abs(self.shear)
        return float(np.sqrt(1 + g * g / 2 + g * np.sqrt(1 + g * g / 4))) * (1 + 1e-12)


def minimum_image(d: np.ndarray, box: PeriodicBox | None) -> np.ndarray:
    """Minimum-image separations on ``box``; d itself when there is no periodic box."""
    return d if box is None else box.minimum_image(d)


class NeighbourSearch:
    """A KD-tree over ``points`` for neighbours within a radius, wrapping periodic axes.

    scipy's cKDTree wraps every axis of its ``boxsize``; a non-periodic axis gets a size so
    large (and the points an offset so central) that no wrap can happen within ``reach``, the
    largest radius that will be asked for.
    """

    def __init__(self, points: np.ndarray, box: PeriodicBox | None = None,
                 reach: float = 0.0):
        from scipy.spatial import cKDTree

        points = np.asarray(points, dtype=float)
        self.box = box
        self.points = points
        if box is None:
            self._size = None
            self.tree = cKDTree(points)
            return
        per = box.periodic
        up = box.untilted(points)
        lo = up.min(axis=0) if len(up) else np.zeros(2)
        span = (np.ptp(up, axis=0) if len(up) else np.zeros(2)) + 4 * reach * box.stretch + 1.0
        self._size = np.where(per, np.where(per, box.lengths, 1.0), 1e3 * span)
        # offset along non-periodic axes: the points sit in the middle of the huge box
        self._origin = np.where(per, box.lo, lo - 0.5 * self._size + 0.5 * span)
        self.tree = cKDTree(self._to_tree(points), boxsize=self._size)

    def _to_tree(self, x: np.ndarray) -> np.ndarray:
        if self._size is None:
            return x
        per = self.box.periodic
        y = self.box.untilted(x) - self._origin
        y = np.where(per, np.mod(y, self._size), y)
        y = np.where(per & (y >= self._size), 0.0, y)
        # far outside the points along a non-periodic axis: no neighbours either way, but
        # cKDTree needs every coordinate inside its box
        return np.where(per, y, np.clip(y, 0.0, 0.999 * self._size))

    @property
    def _tilted(self) -> bool:
        return self.box is not None and bool(self.box.tilt)

    def _within(self, a: np.ndarray, b: np.ndarray, r) -> np.ndarray:
        """Whether the distance of a[k] and b[k] on the torus is at most r. The search radius
        may exceed half the cell, where :meth:`PeriodicBox.minimum_image` need not give the
        shortest image: the images one lattice step around it are checked too."""
        d = self.box.minimum_image(b - a)
        lx, ly = self.box.lengths
        best = np.hypot(d[..., 0], d[..., 1])
        for n in (-1, 0, 1):
            for m in (-1, 0, 1):
                if (n or m) and (np.isfinite(lx) or not n):
                    e = d + (n * (lx if np.isfinite(lx) else 0.0) + m * self.box.tilt,
                             m * ly)
                    best = np.minimum(best, np.hypot(e[..., 0], e[..., 1]))
        return best <= r

    def pairs(self, r: float) -> np.ndarray:
        """Index pairs (P, 2), i < j, of the points closer than r."""
        if not self._tilted:
            return self.tree.query_pairs(r, output_type="ndarray").astype(np.int64)
        p = self.tree.query_pairs(r * self.box.stretch, output_type="ndarray").astype(np.int64)
        return p[self._within(self.points[p[:, 0]], self.points[p[:, 1]], r)]

    def near(self, queries: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """(query index, point index) of every point within r of each query point."""
        from scipy.spatial import cKDTree

        queries = np.asarray(queries, dtype=float)
        q = cKDTree(self._to_tree(queries), boxsize=self._size)
        reach = r * self.box.stretch if self._tilted else r
        m = q.sparse_distance_matrix(self.tree, reach, output_type="ndarray")
        i, j = m["i"].astype(np.int64), m["j"].astype(np.int64)
        if self._tilted:
            ok = self._within(queries[i], self.points[j], r)
            i, j = i[ok], j[ok]
        return i, j

    def ball(self, queries: np.ndarray, r) -> list[list[int]]:
        """For each query point, the indices of the points within r (scalar or per query)."""
        queries = np.asarray(queries, dtype=float)
        if not self._tilted:
            return self.tree.query_ball_point(self._to_tree(queries), r)
        # candidates within the stretched radius on the unsheared image, then the true
        # minimum-image distances of all of them at once, split back per query
        rq = np.broadcast_to(np.asarray(r, dtype=float), (len(queries),))
        near = self.tree.query_ball_point(self._to_tree(queries), rq * self.box.stretch)
        counts = np.array([len(n) for n in near], np.int64)
        flat = (np.concatenate([np.asarray(n, np.int64) for n in near]) if counts.sum()
                else np.zeros(0, np.int64))
        q = np.repeat(np.arange(len(queries)), counts)
        ok = self._within(queries[q], self.points[flat], rq[q])
        cuts = np.cumsum(np.bincount(q[ok], minlength=len(queries)))[:-1]
        return [part.tolist() for part in np.split(flat[ok], cuts)]
