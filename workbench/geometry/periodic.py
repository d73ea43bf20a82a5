"""Periodic boxes: minimum images and neighbour search that honour periodic axes.

A packing from a periodic simulation lives on a torus along its periodic axes. Every
separation between grains, contacts, loops or evaluation points is then a minimum image,
and every neighbour search wraps. This module is the one place that knows how.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PeriodicBox:
    """The box ``lo`` + [0, L) with side lengths ``lengths``: inf along non-periodic axes."""

    lo: np.ndarray
    lengths: np.ndarray

    @classmethod
    def from_box(cls, box, periodic) -> PeriodicBox | None:
        """The periodic box of ``box`` = (xmin, ymin, xmax, ymax), or None if no axis wraps."""
        if box is None or not any(periodic):
            return None
        lo = np.array(box[:2], dtype=float)
        L = np.array([box[2] - box[0], box[3] - box[1]], dtype=float)
        return cls(lo, np.where(np.asarray(periodic, dtype=bool), L, np.inf))

    @property
    def periodic(self) -> np.ndarray:
        return np.isfinite(self.lengths)

    @property
    def min_length(self) -> float:
        """The shortest periodic side."""
        return float(self.lengths[self.periodic].min())

    def minimum_image(self, d: np.ndarray) -> np.ndarray:
        """Minimum-image vectors of separations d (..., 2)."""
        per = self.periodic
        L = np.where(per, self.lengths, 1.0)
        return np.where(per, d - L * np.round(d / L), d)

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """Points mapped into the box along periodic axes (others unchanged)."""
        per = self.periodic
        L = np.where(per, self.lengths, 1.0)
        y = np.where(per, self.lo + np.mod(x - self.lo, L), x)
        return np.where(per & (y - self.lo >= L), self.lo, y)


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
        if box is None:
            self._size = None
            self.tree = cKDTree(points)
            return
        per = box.periodic
        lo = points.min(axis=0) if len(points) else np.zeros(2)
        span = (np.ptp(points, axis=0) if len(points) else np.zeros(2)) + 4 * reach + 1.0
        self._size = np.where(per, np.where(per, box.lengths, 1.0), 1e3 * span)
        # offset along non-periodic axes: the points sit in the middle of the huge box
        self._origin = np.where(per, box.lo, lo - 0.5 * self._size + 0.5 * span)
        self.tree = cKDTree(self._to_tree(points), boxsize=self._size)

    def _to_tree(self, x: np.ndarray) -> np.ndarray:
        if self._size is None:
            return x
        per = self.box.periodic
        y = x - self._origin
        y = np.where(per, np.mod(y, self._size), y)
        y = np.where(per & (y >= self._size), 0.0, y)
        # far outside the points along a non-periodic axis: no neighbours either way, but
        # cKDTree needs every coordinate inside its box
        return np.where(per, y, np.clip(y, 0.0, 0.999 * self._size))

    def pairs(self, r: float) -> np.ndarray:
        """Index pairs (P, 2), i < j, of the points closer than r."""
        return self.tree.query_pairs(r, output_type="ndarray").astype(np.int64)

    def near(self, queries: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """(query index, point index) of every point within r of each query point."""
        from scipy.spatial import cKDTree

        q = cKDTree(self._to_tree(np.asarray(queries, dtype=float)), boxsize=self._size)
        m = q.sparse_distance_matrix(self.tree, r, output_type="ndarray")
        return m["i"].astype(np.int64), m["j"].astype(np.int64)

    def ball(self, queries: np.ndarray, r) -> list[list[int]]:
        """For each query point, the indices of the points within r (scalar or per query)."""
        return self.tree.query_ball_point(self._to_tree(np.asarray(queries, dtype=float)), r)
