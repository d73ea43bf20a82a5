"""Integration along the boundary: Gauss–Legendre rules on arc-length intervals, split where a
load is not smooth.

Every boundary integral of the workbench (tractions to boundary data, tributary loads of
boundary contacts, boundary moments, hole conditions) is a composite Gauss rule over
parameter intervals of the boundary pieces; the intervals end at every corner and at every
breakpoint a traction declares (PiecewiseTraction, below), so that
patch loads integrate exactly.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from workbench.geometry.domain import Piece


@runtime_checkable
class PiecewiseTraction(Protocol):
    """A traction with known points of non-smoothness along each boundary piece, so that
    boundary integrals split there and stay exact for patch loads."""

    def breakpoints(self, piece: Piece) -> list[float]:
        """Parameters u in (0, 1) on the piece where the traction jumps or kinks."""
        ...


@lru_cache(maxsize=16)
def gauss_rule(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [0, 1]."""
    xi, w = np.polynomial.legendre.leggauss(order)
    return 0.5 * (xi + 1.0), 0.5 * w


def composite_rule(a: np.ndarray, b: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (n·order,) and weights of a Gauss rule on each interval [a_i, b_i]."""
    xi, wq = gauss_rule(order)
    a, b = np.asarray(a, float), np.asarray(b, float)
    x = (a[:, None] + (b - a)[:, None] * xi[None, :]).ravel()
    w = ((b - a)[:, None] * wq[None, :]).ravel()
    return x, w


def traction_breakpoints(traction, piece: Piece) -> list[float]:
    """Where a traction declares it jumps or kinks on the piece (parameters u in [0, 1])."""
    if isinstance(traction, PiecewiseTraction):
        return list(traction.breakpoints(piece))
    return []


def curve_rule(pieces, order: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 2) and arc-length weights (n,) of a Gauss rule on each piece."""
    xi, wq = gauss_rule(order)
    pts = np.concatenate([p.point(xi) for p in pieces])
    w = np.concatenate([wq * p.length for p in pieces])
    return pts, w


def boundary_edges(triangles: np.ndarray) -> np.ndarray:
    """Edges (B, 2) of a triangle mesh that belong to exactly one triangle, oriented as in
    that triangle (so counter-clockwise triangles give a counter-clockwise outer boundary)."""
    t = np.asarray(triangles)
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    _, inv, counts = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True,
                               return_counts=True)
    return e[counts[inv.ravel()] == 1]
