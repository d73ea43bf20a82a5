"""Packing source ``synthetic``: isostatic networks of rigid convex grains (docs/theory.md §2).

Construction. Well-spread random seeds (uniform, then Lloyd-relaxed towards a centroidal
Voronoi tessellation) are tessellated; a grain sits at every Voronoi vertex and touches its
three neighbours along the Voronoi edges, so every bulk grain has z = 3 (frictional
isostaticity) and the loops are the Voronoi cells. Each grain is the triangle spanned by the
midpoints of its three edges: these corner triangles of convex cells are convex and meet only
at the shared midpoints, so the grains are rigid, non-overlapping and in point contact; the
contact point is the edge midpoint and, the contact being corner to corner, the normal is
taken along the branch vector (as for disks).

Fabric control. The reference network is mapped by ``x ↦ Φ(A x)``: A is an area-preserving
stretch (principal stretch ratio ``stretch`` along the direction ``angle``), so the mean fabric
becomes ``A F₀ A^T`` (ratio of F's eigenvalues ≈ stretch²); Φ stretches along the direction
``modulation_angle`` by the local factor ``a(u) = 1 + gradient (u - u_c) + amplitude
sin(2π u / period)`` (u the final coordinate along that direction, u_c the box centre), which
multiplies F's component along that direction by about a(u)². Deterministic for a seed.

Lengths: ``loop_size`` is the square root of the mean loop (cell) area of the reference
network, so the default 1.6 gives a mean branch vector ≈ 1 (the grain size is the length unit,
docs/theory.md §1); the measured mean branch length is in the provenance.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field

from workbench import Context, PackingSource, Params, hookimpl
from workbench.errors import PackingError
from workbench.grains.packing import Packing

if TYPE_CHECKING:
    from scipy.spatial import Delaunay


#: Lloyd rounds a synthetic packing may ask for
MAX_LLOYD = 200


class SyntheticParams(Params):
    #: box [Lx, Ly] (final coordinates, from the origin) or a target number of grains (square)
    size: list[float] | int = 2000
    #: numpy's generator takes seeds from 0 to 2^64 - 1
    seed: int = Field(0, ge=0, le=2**64 - 1)
    #: √(mean loop area) of the reference network, length units
    loop_size: float = Field(1.6, gt=0)
    #: principal stretch ratio of the affine map A (1 = isotropic)
    stretch: float = 1.0
    #: direction of the larger stretch, degrees from x
    angle: float = 0.0
    #: linear gradient of the local stretch a(u), per unit length along the modulation direction
    gradient: float = 0.0
    #: stripes: a(u) gets amplitude·sin(2π u / period)
    stripes_period: float | None = Field(None, gt=0)
    stripes_amplitude: float = 0.0
    #: direction u of the modulation, degrees from x
    modulation_angle: float = 0.0
    periodic: bool = False
    #: Lloyd relaxation rounds of the seeds (each a Voronoi tessellation of every seed; the
    #: seeds have settled long before MAX_LLOYD)
    lloyd: int = Field(10, ge=0, le=MAX_LLOYD)
    #: friction coefficient recorded in the packing (z = 3 stability needs friction; used by
    #: the Coulomb check of docs/theory.md §8); none by default
    mu: float | None = Field(None, ge=0)


def _circumcenters(p: np.ndarray) -> np.ndarray:
    """Circumcentres of triangles p (T, 3, 2)."""
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    bx, by = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    cx, cy = c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]
    d = 2.0 * (bx * cy - by * cx)
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    return np.stack([a[:, 0] + ux, a[:, 1] + uy], 1)


def _cell_centroids(pts: np.ndarray, tri: Delaunay) -> tuple[np.ndarray, np.ndarray]:
    """Centroids and areas of the Voronoi cells of pts, from the Delaunay triangles: the cell
    of seed a is the union over its triangles (a, b, c) of the kites a, m_ab, o, m_ac (o the
    circumcentre, m the edge midpoints), summed with signed areas. Cells of hull seeds are
    unbounded and come out wrong; callers must not use them."""
    s = tri.simplices.copy()
    q = pts[s]
    orient = ((q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1])
              - (q[:, 1, 1] - q[:, 0, 1]) * (q[:, 2, 0] - q[:, 0, 0]))
    flip = orient < 0
    s[flip, 1], s[flip, 2] = s[flip, 2].copy(), s[flip, 1].copy()
    q = pts[s]
    o = _circumcenters(q)
    n = len(pts)
    A = np.zeros(n)
    M = np.zeros((n, 2))
    for k in range(3):
        a, b, c = q[:, k], q[:, (k + 1) % 3], q[:, (k + 2) % 3]
        mab, mac = 0.5 * (a + b), 0.5 * (a + c)
        for u, v in ((mab, o), (o, mac)):
            ar = 0.5 * ((u[:, 0] - a[:, 0]) * (v[:, 1] - a[:, 1])
                        - (u[:, 1] - a[:, 1]) * (v[:, 0] - a[:, 0]))
            cen = (a + u + v) / 3.0
            A += np.bincount(s[:, k], weights=ar, minlength=n)
            M += np.stack([np.bincount(s[:, k], weights=ar * cen[:, d], minlength=n)
                           for d in range(2)], 1)
    return M / A[:, None], A


def _images(seeds: np.ndarray, L: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Seeds plus their periodic images within ``margin`` of the box; returns the points and
    the original index of each."""
    pts, idx = [seeds], [np.arange(len(seeds))]
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dx == 0 and dy == 0:
                continue
            sh = seeds + np.array([dx, dy]) * L
            keep = ((sh[:, 0] > -margin) & (sh[:, 0] < L[0] + margin)
                    & (sh[:, 1] > -margin) & (sh[:, 1] < L[1] + margin))
            pts.append(sh[keep])
            idx.append(np.nonzero(keep)[0])
    return np.concatenate(pts), np.concatenate(idx)


def _lloyd(seeds: np.ndarray, lo: np.ndarray, hi: np.ndarray, rounds: int, ls: float,
           periodic: bool) -> np.ndarray:
    """Lloyd relaxation: move seeds to their cell centroids. Bounded: seeds within 2 loop
    sizes of the region's edge stay fixed (their cells are cut by the hull). Periodic: cells
    are completed by images."""
    from scipy.spatial import Delaunay

    x = seeds.copy()
    L = hi - lo
    for _ in range(rounds):
        if periodic:
            pts, _ = _images(x - lo, L, 4 * ls)
            cen, _ = _cell_centroids(pts, Delaunay(pts))
            x = lo + np.mod(cen[:len(x)], L)
        else:
            cen, _ = _cell_centroids(x, Delaunay(x))
            inner = np.all((x > lo + 2 * ls) & (x < hi - 2 * ls), axis=1)
            x[inner] = np.clip(cen[inner], lo, hi)
    return x


def _voronoi(seeds: np.ndarray, lo: np.ndarray, hi: np.ndarray, periodic: bool, ls: float):
    """Voronoi vertices (circumcentres) and edges (pairs of adjacent Delaunay triangles) with
    their edge vectors. Periodic: one vertex per triangle whose circumcentre is in the box,
    edges to the in-box copy of the neighbour."""
    from scipy.spatial import Delaunay, cKDTree

    L = hi - lo
    if not periodic:
        tri = Delaunay(seeds)
        cc = _circumcenters(seeds[tri.simplices])
        t = np.repeat(np.arange(len(cc)), 3)
        nb = tri.neighbors.reshape(-1)
        ok = (nb >= 0) & (t < nb)
        i, j = t[ok], nb[ok]
        return cc, np.stack([i, j], 1), cc[j] - cc[i]
    pts, _ = _images(seeds - lo, L, 4 * ls)
    tri = Delaunay(pts)
    cc = _circumcenters(pts[tri.simplices])
    inbox = np.all((cc >= 0) & (cc < L), axis=1)
    prim = np.nonzero(inbox)[0]
    tree = cKDTree(np.mod(cc[prim], L), boxsize=L)
    t = np.repeat(prim, 3)
    nb = tri.neighbors[prim].reshape(-1)
    if np.any(nb < 0):
        raise PackingError("synthetic: periodic tessellation incomplete (box too small for "
                           "the loop size)")
    d, k = tree.query(np.mod(cc[nb], L))
    if np.any(d > 1e-7 * ls):
        raise PackingError("synthetic: periodic tessellation could not be matched across the "
                           "box (box too small for the loop size?)")
    pos = -np.ones(len(cc), np.int64)
    pos[prim] = np.arange(len(prim))
    i, j = pos[t], k
    vec = cc[nb] - cc[t]
    a, b = np.minimum(i, j), np.maximum(i, j)
    key = a * len(prim) + b
    _, u = np.unique(key, return_index=True)
    i, j, vec = i[u], j[u], vec[u]
    return lo + cc[prim], np.stack([i, j], 1), vec


class _Modulation:
    """Φ: stretch by a(u) along e; u the final coordinate along e. W = Φ⁻¹ along e is
    W(u) = ∫ du / a(u), tabulated; Φ along e is its inverse by interpolation."""

    def __init__(self, p: SyntheticParams, u_lo: float, u_hi: float, u_c: float):
        th = np.radians(p.modulation_angle)
        self.e = np.array([np.cos(th), np.sin(th)])
        self.eperp = np.array([-self.e[1], self.e[0]])
        self.p = p
        self.active = p.gradient != 0 or (p.stripes_period is not None
                                           and p.stripes_amplitude != 0)
        self.u = np.linspace(u_lo, u_hi, 20001)
        a = self.a(self.u, u_c)
        if np.any(a <= 0.05):
            raise PackingError(
                "synthetic: the modulation makes the local stretch a(u) = 1 + gradient (u - u_c)"
                f" + amplitude sin(2π u/period) fall to {a.min():.3g} in the box; it must stay "
                "positive (reduce gradient or stripes_amplitude)")
        ia = 1.0 / a
        W = np.concatenate([[0.0], np.cumsum(0.5 * (ia[1:] + ia[:-1]) * np.diff(self.u))])
        self.W = W - np.interp(u_c, self.u, W) + u_c
        self.u_c = u_c

    def a(self, u: np.ndarray, u_c: float) -> np.ndarray:
        p = self.p
        out = 1.0 + p.gradient * (u - u_c)
        if p.stripes_period is not None and p.stripes_amplitude != 0:
            out = out + p.stripes_amplitude * np.sin(2 * np.pi * u / p.stripes_period)
        return out

    def inverse(self, x: np.ndarray) -> np.ndarray:
        """final → intermediate"""
        if not self.active:
            return x
        u, v = x @ self.e, x @ self.eperp
        return np.outer(np.interp(u, self.u, self.W), self.e) + np.outer(v, self.eperp)

    def forward(self, x: np.ndarray) -> np.ndarray:
        """intermediate → final"""
        if not self.active:
            return x
        u, v = x @ self.e, x @ self.eperp
        return np.outer(np.interp(u, self.W, self.u), self.e) + np.outer(v, self.eperp)


def stretch_matrix(stretch: float, angle_deg: float) -> np.ndarray:
    """Area-preserving A = R diag(√s, 1/√s) R^T: principal stretch ratio s along angle."""
    th = np.radians(angle_deg)
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return R @ np.diag([np.sqrt(stretch), 1 / np.sqrt(stretch)]) @ R.T


def make_synthetic(p: SyntheticParams | None = None, **kw) -> Packing:
    """The synthetic packing for parameters p (or keyword parameters)."""
    p = p or SyntheticParams.model_validate(kw)
    ls = p.loop_size
    if not ls > 0:
        raise PackingError(f"synthetic: loop_size must be > 0, got {ls}")
    if not p.stretch > 0:
        raise PackingError(f"synthetic: stretch must be > 0, got {p.stretch}")
    if p.stripes_period is not None and not p.stripes_period > 0:
        raise PackingError(f"synthetic: stripes_period must be > 0, got {p.stripes_period}")
    if not abs(p.stripes_amplitude) < 1:
        raise PackingError("synthetic: |stripes_amplitude| must be < 1")
    if p.lloyd < 0:
        raise PackingError("synthetic: lloyd must be ≥ 0")
    if isinstance(p.size, int):
        if p.size < 20:
            raise PackingError(f"synthetic: size = {p.size} grains is too few (≥ 20)")
        side = float(np.sqrt(p.size / 2.0) * ls)     # two Voronoi vertices per cell
        Lf = np.array([side, side])
    else:
        if len(p.size) != 2 or not all(s > 0 for s in p.size):
            raise PackingError(f"synthetic: size must be a grain count or [Lx, Ly] > 0, "
                               f"got {p.size}")
        Lf = np.array(p.size, float)
    if np.any(Lf < 6 * ls):
        raise PackingError(f"synthetic: box {Lf.tolist()} is too small for loop_size {ls} "
                           "(each side ≥ 6 loop sizes)")
    rng = np.random.default_rng(p.seed)
    A = stretch_matrix(p.stretch, p.angle)
    Ainv = np.linalg.inv(A)
    th = np.radians(p.modulation_angle)
    e = np.array([np.cos(th), np.sin(th)])
    corners = np.array([[0, 0], [Lf[0], 0], [Lf[0], Lf[1]], [0, Lf[1]]], float)
    proj = corners @ e
    u_c = float(0.5 * Lf @ e)
    margin = 6 * ls
    if p.periodic:
        if p.gradient != 0:
            raise PackingError("synthetic: a linear gradient is not periodic; use periodic = "
                               "false or stripes")
        if abs(np.sin(2 * np.radians(p.angle))) > 1e-12 and p.stretch != 1:
            raise PackingError("synthetic: a periodic box needs the stretch along x or y "
                               "(angle a multiple of 90°)")
        mod_active = p.stripes_period is not None and p.stripes_amplitude != 0
        if mod_active:
            if abs(np.sin(2 * th)) > 1e-12:
                raise PackingError("synthetic: periodic stripes need modulation_angle a "
                                   "multiple of 90°")
            Lu = Lf[int(abs(e[1]) > 0.5)]
            nper = Lu / p.stripes_period
            if abs(nper - round(nper)) > 1e-9:
                raise PackingError(f"synthetic: periodic stripes need the box side {Lu} to be "
                                   f"a whole number of periods (period {p.stripes_period})")
        mod = _Modulation(p, float(proj.min() - margin), float(proj.max() + margin), u_c)
        Li = np.abs(mod.inverse(Lf[None, :] * 1.0)[0] - mod.inverse(np.zeros((1, 2)))[0])
        lo_i = mod.inverse(np.zeros((1, 2)))[0]
        Lr = np.abs(Ainv @ Li)                        # A diagonal here (up to a 90° swap)
        lo_r = Ainv @ lo_i
        lo, hi = lo_r, lo_r + Lr
    else:
        mod = _Modulation(p, float(proj.min() - 2 * margin), float(proj.max() + 2 * margin),
                          u_c)
        s = np.linspace(0, 1, 400)[:, None]
        edge = np.concatenate([corners[k] + s * (corners[(k + 1) % 4] - corners[k])
                               for k in range(4)])
        ref = mod.inverse(edge) @ Ainv.T
        lo, hi = ref.min(0) - margin, ref.max(0) + margin
    nseed = int(round(np.prod(hi - lo) / ls ** 2))
    seeds = lo + rng.random((nseed, 2)) * (hi - lo)
    seeds = _lloyd(seeds, lo, hi, p.lloyd, ls, p.periodic)
    vert, pairs, _ = _voronoi(seeds, lo, hi, p.periodic, ls)
    # map: reference → A → Φ
    xf = mod.forward(vert @ A.T)
    i, j = pairs[:, 0], pairs[:, 1]
    if p.periodic:
        # branch vectors: minimum images of the mapped, wrapped positions (edges are much
        # shorter than the box, so this is the mapped edge itself)
        xf = np.mod(xf, Lf)
        b = xf[j] - xf[i]
        b -= Lf * np.round(b / Lf)
        keep_v = np.ones(len(xf), bool)
        keep_e = np.ones(len(i), bool)
    else:
        keep_v = np.all((xf >= 0) & (xf <= Lf), axis=1)
        keep_e = keep_v[i] & keep_v[j]
        b = xf[j] - xf[i]
    # grain areas: triangle of the three edge midpoints (Voronoi vertices have degree 3)
    deg_all = np.bincount(i, minlength=len(xf)) + np.bincount(j, minlength=len(xf))
    half = np.concatenate([0.5 * b, -0.5 * b])
    owner = np.concatenate([i, j])
    o = np.argsort(owner, kind="stable")
    grain_area = np.zeros(len(xf))
    idx3 = np.nonzero(deg_all == 3)[0]       # hull vertices of a bounded tessellation: skip
    starts = np.searchsorted(owner[o], idx3)
    h3 = np.stack([half[o][starts + k] for k in range(3)], 1)
    cr = ((h3[:, 1, 0] - h3[:, 0, 0]) * (h3[:, 2, 1] - h3[:, 0, 1])
          - (h3[:, 1, 1] - h3[:, 0, 1]) * (h3[:, 2, 0] - h3[:, 0, 0]))
    grain_area[idx3] = 0.5 * np.abs(cr)
    new = -np.ones(len(xf), np.int64)
    new[keep_v] = np.arange(int(keep_v.sum()))
    centers = xf[keep_v]
    ci, cj, cb = new[i[keep_e]], new[j[keep_e]], b[keep_e]
    cpts = centers[ci] + 0.5 * cb
    if p.periodic:
        cpts = np.mod(cpts, Lf)
    blen = np.hypot(cb[:, 0], cb[:, 1])
    normals = cb / blen[:, None]
    phi = float(grain_area[keep_v].sum() / np.prod(Lf))
    prov = {"source": "synthetic", "params": p.model_dump(), "file": "synthetic",
            "grain_shape": "triangle of the midpoints of the grain's three contacts",
            "area_fraction": phi, "mean_branch_length": float(blen.mean()),
            "stretch_matrix": A.tolist(), "seeds": nseed}
    return Packing(centers=centers, contacts=np.stack([ci, cj], 1), contact_points=cpts,
                   normals=normals, box=(0.0, 0.0, float(Lf[0]), float(Lf[1])),
                   periodic=(p.periodic, p.periodic), mu=p.mu, provenance=prov)


class SyntheticSource(PackingSource):
    name = "synthetic"
    description = ("isostatic (z = 3) network of rigid convex grains on a Lloyd-relaxed "
                   "Voronoi tessellation, with affine anisotropy and fabric modulation")
    Params = SyntheticParams

    def estimate_grains(self, params: SyntheticParams) -> int:
        """Grains the packing will have: the count asked for, or two per loop_size² of box."""
        if isinstance(params.size, int):
            return params.size
        lx, ly = (list(params.size) + [0.0, 0.0])[:2]
        return int(min(2.0 * lx * ly / max(params.loop_size, 1e-300) ** 2, 1e18))

    def load(self, params: SyntheticParams, context: Context) -> Packing:
        return make_synthetic(params)


@hookimpl
def stressgeo_packing_sources():
    return [SyntheticSource]
