"""Which columns of a grain table without names are x, y, z and r: told by content, or refused.

A table with a header (or a ``# x y z r`` / YADE ``#format x_y_z_r`` comment line) is read by
its names. Without names the column count and the values decide, and a table that fits more
than one layout (or none) is refused with the reasons, never guessed:

* ``x y r`` (3 columns) or ``x y r <other>`` (4): the third column is radius-like;
* ``x y z r`` (4 columns, YADE's ``export.text`` without its ``#format`` line) or ``x y z r
  clumpId`` (5 columns, as YADE's ``SpherePack.save`` writes, ``-1`` for no clump): the
  fourth column is radius-like and the third is not.

A column is radius-like when every value is positive, it is narrow (its spread is at most
``RADIUS_SPREAD`` of the packing's in-plane extent and its largest value at most
``RADIUS_RATIO`` times its smallest: radii vary little, coordinates span the packing) and the
grains it describes do not overlap wholesale (the median diameter is at most
``OVERLAP_FACTOR`` times the median distance to the nearest neighbour, measured with the
candidate's own coordinates).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: largest spread of a radius column, as a fraction of the packing's in-plane extent
RADIUS_SPREAD = 0.2
#: largest ratio of the largest to the smallest radius
RADIUS_RATIO = 20.0
#: largest ratio of the median diameter to the median nearest-neighbour distance
OVERLAP_FACTOR = 3.0


@dataclass(frozen=True)
class Layout:
    """Column indices of x, y, r and (for a 3D table) z; why the layout was chosen."""

    x: int
    y: int
    r: int
    z: int | None
    why: str


def radius_like(col: np.ndarray, coords: np.ndarray) -> tuple[bool, str]:
    """Whether ``col`` reads as the radii of grains at ``coords`` (N, 2 or 3), and why not."""
    col = np.asarray(col, float)
    if not np.all(col > 0):
        return False, f"it has values ≤ 0 (smallest {col.min():.4g})"
    extent = float(max(np.ptp(coords[:, 0]), np.ptp(coords[:, 1]))) or float(col.max())
    if np.ptp(col) > RADIUS_SPREAD * extent:
        return False, (f"its values spread over {col.min():.4g} .. {col.max():.4g}, like a "
                       f"coordinate (more than {RADIUS_SPREAD:g} of the in-plane extent "
                       f"{extent:.4g})")
    if col.max() > RADIUS_RATIO * col.min():
        return False, f"its largest value is over {RADIUS_RATIO:g} times its smallest"
    if len(col) >= 2:
        from scipy.spatial import cKDTree

        d, _ = cKDTree(coords).query(coords, k=2)
        nn = float(np.median(d[:, 1]))
        if nn > 0 and 2 * np.median(col) > OVERLAP_FACTOR * nn:
            return False, (f"as radii the grains would overlap wholesale (median diameter "
                           f"{2 * np.median(col):.4g}, median neighbour distance {nn:.4g})")
    return True, ""


def grain_layout(data: np.ndarray, path_name: str) -> Layout:
    """The layout of a grain table without column names; ValueError naming why when unsure."""
    ncol = data.shape[1]
    xy = data[:, :2]
    hint = ("name the columns: a header line (x y r, or x y z r) or [packing] grain_columns = "
            "{x = 0, y = 1, r = 2}")
    if ncol < 3:
        raise ValueError(f"{ncol} columns without names: a grain table needs x y r; {hint}")
    ok2, why2 = radius_like(data[:, 2], xy)
    if ncol == 3:
        if ok2:
            return Layout(0, 1, 2, None, "3 columns, the third radius-like: x y r")
        raise ValueError(f"3 columns without names, and the third is not a radius: {why2} "
                         f"(x y z without radii?); {hint}")
    if ncol == 4:
        ok3, why3 = radius_like(data[:, 3], data[:, :3])
        if ok3 and not ok2:
            return Layout(0, 1, 3, 2, "4 columns, the fourth radius-like and the third not "
                                      "(YADE's x y z r spheres): x y z r")
        if ok2 and not ok3:
            return Layout(0, 1, 2, None, "4 columns, the third radius-like and the fourth not: "
                                         "x y r and one more column")
        if ok2 and ok3:
            raise ValueError("4 columns without names, and both the third and the fourth could "
                             f"be radii (x y r ... or x y z r?); {hint}")
        raise ValueError(f"4 columns without names, and neither the third ({why2}) nor the "
                         f"fourth ({why3}) is a radius; {hint}")
    if ncol == 5:
        ok3, why3 = radius_like(data[:, 3], data[:, :3])
        clump = data[:, 4]
        if ok3 and not ok2 and np.all(clump == np.round(clump)) and np.all(clump >= -1):
            return Layout(0, 1, 3, 2, "5 columns, the fourth radius-like, the third not and the "
                                      "fifth a clump id (as YADE's SpherePack.save writes): x y "
                                      "z r clumpId")
    raise ValueError(f"{ncol} columns without names; {hint}")
