"""The domain's sample grid: cell centres of a uniform grid over the bounding box, kept where
inside Ω (equal weights, so counts are area fractions). The verdict, its maps and the type
certificate sample on it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from workbench.geometry.domain import Domain


def sample_grid(domain: Domain, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell centres xs (nx,), ys (ny,) of a uniform grid over the bounding box and the mask
    (nx·ny,) of those inside Ω (ij order, x slowest)."""
    x0, y0, x1, y1 = domain.bbox
    hmax = max(x1 - x0, y1 - y0) / samples
    nx, ny = max(int(round((x1 - x0) / hmax)), 2), max(int(round((y1 - y0) / hmax)), 2)
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    return xs, ys, domain.contains(pts)


def sample_points(domain: Domain, samples: int) -> tuple[np.ndarray, tuple[int, int]]:
    """Cell centres of a uniform grid over the bounding box, kept where inside Ω (equal
    weights, so counts are area fractions)."""
    xs, ys, inside = sample_grid(domain, samples)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    return pts[inside], (len(xs), len(ys))
