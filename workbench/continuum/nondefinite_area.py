"""The area and extent of a fabric's non-definite set (docs/theory.md §6, type certified).

The verdict's sample grid locates degenerate or negative samples and the local minima below
them; this module measures the set around them on sub-samples of the grid cells, refined
where the set is small, so that a negative disk far smaller than a cell gets its area.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from workbench.geometry.domain import Domain

__all__ = ["measure_region", "SUBCELLS", "RESOLVED", "REFINE_DEPTH"]

#: sub-samples per side of each grid cell around a non-definite region (area measure); a
#: region resolved by fewer than RESOLVED of them is measured again one level finer, at
#: most REFINE_DEPTH times
SUBCELLS = 16
RESOLVED = 256
REFINE_DEPTH = 2


def _measure(classify, domain, origin, centres, dx, dy, depth=0):
    """Negative and degenerate area within the cells (centres, dx × dy), from SUBCELLS²
    sub-samples each; where fewer than RESOLVED sub-samples are non-definite, the sub-cells
    at and around them are measured again one level finer (up to REFINE_DEPTH levels).
    Returns the two areas, the non-definite points, the samples taken and the finest
    sub-cell area."""
    s = (np.arange(SUBCELLS) + 0.5) / SUBCELLS - 0.5
    su, sv = np.meshgrid(s * dx, s * dy, indexing="ij")
    sub = (centres[:, None, :] + np.stack([su.ravel(), sv.ravel()], 1)[None]).reshape(-1, 2)
    inside = domain.contains(sub) if len(sub) else np.zeros(0, bool)
    code = np.zeros(len(sub), int)
    if inside.any():
        code[inside] = classify(sub[inside])
    sdx, sdy = dx / SUBCELLS, dy / SUBCELLS
    bad = code != 0
    neg, deg = (code == 2).sum() * sdx * sdy, (code == 1).sum() * sdx * sdy
    if depth < REFINE_DEPTH and 0 < bad.sum() < RESOLVED:
        # sub-cells lie on the lattice origin + (m + 1/2)(sdx, sdy): take the 3×3 around each
        # non-definite one; their coarse count is replaced by the finer measure
        m = np.floor((sub[bad] - origin) / (sdx, sdy)).astype(np.int64)
        m = np.unique((m[:, None, :] + np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1]),
                                                -1).reshape(1, 9, 2)).reshape(-1, 2), axis=0)
        fine = origin + (m + 0.5) * (sdx, sdy)
        n2, d2, pts, count, area = _measure(classify, domain, origin, fine, sdx, sdy, depth + 1)
        return n2, d2, pts, len(sub) + count, area
    return float(neg), float(deg), sub[bad], len(sub), float(sdx * sdy)


def measure_region(domain: Domain, xs: np.ndarray, ys: np.ndarray, inside_full: np.ndarray,
                   code_full: np.ndarray, seeds: np.ndarray, classify: Callable):
    """Area fractions (negative, degenerate) of the non-definite set, the non-definite
    sub-sample points, their count and the area one sub-sample stands for. Cells whose 3×3
    neighbourhood is non-definite at every sample count whole; the other cells at and around
    non-definite samples and minima (``seeds``) are measured on sub-samples (_measure);
    ``classify`` maps points (N, 2) to type codes (0 definite, 1 degenerate, 2 negative)."""
    nx, ny = len(xs), len(ys)
    dx, dy = xs[1] - xs[0], ys[1] - ys[0]
    code = code_full.reshape(nx, ny)
    bad = code != 0
    mark = bad.copy()
    for p in seeds:
        i, j = int(round((p[0] - xs[0]) / dx)), int(round((p[1] - ys[0]) / dy))
        mark[min(max(i, 0), nx - 1), min(max(j, 0), ny - 1)] = True
    near = np.zeros_like(mark)
    whole = bad.copy()
    Pm, Pc = np.pad(mark, 1), np.pad(code, 1)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            near |= Pm[1 + di:1 + di + nx, 1 + dj:1 + dj + ny]
            whole &= Pc[1 + di:1 + di + nx, 1 + dj:1 + dj + ny] == code
    I, J = np.nonzero(near & ~whole)
    origin = np.array([xs[0] - 0.5 * dx, ys[0] - 0.5 * dy])
    neg, deg, pts, count, area = _measure(classify, domain, origin,
                                          np.stack([xs[I], ys[J]], 1), dx, dy)
    total = inside_full.sum() * dx * dy
    neg += (whole & (code == 2)).sum() * dx * dy
    deg += (whole & (code == 1)).sum() * dx * dy
    return float(neg / total), float(deg / total), pts, count, area
