"""Boundary contacts of a grain system and the loads the outside world puts on them.

The *system* is a set of force-bearing grains S (docs/theory.md §9). At boundary contact b
(grain g ∈ S, contact point r^b, unit normal n^b from g outwards) the applied load is the
traction integrated over the contact's tributary stretch of boundary, F^b = -∫_b t ds with t =
σ·n the compressive-positive traction of docs/theory.md §1 (a pressure P gives F^b ≈ -P n ds,
pushing inwards). The tributary stretches come from cutting the boundary where each branch
vector (grain → partner, or grain → wall contact point) crosses it, ordering the crossings by
arc length along each boundary loop (or wall) and splitting between neighbours at the
midpoints; ∫ t ds is composite Gauss–Legendre with breakpoints at corners. The loads are
checked for zero net force and moment (docs/theory.md §5) and then given the smallest rigid
correction that balances them exactly with the lever arms at r^b.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from workbench.continuum.equilibrium import balancing_correction, check_equilibrium
from workbench.errors import LoadingError
from workbench.geometry.boundary import composite_rule, traction_breakpoints
from workbench.geometry.domain import Domain, Piece, Segment
from workbench.geometry.periodic import minimum_image
from workbench.grains.network import ContactNetwork

TractionFn = Callable[[np.ndarray, Piece, np.ndarray], np.ndarray]
"""(points (N, 2), piece, u (N,)) -> tractions (N, 2)."""

_GAUSS = 8   # Gauss–Legendre nodes per sub-interval of the tributary integrals


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b = a_x b_y - a_y b_x (docs/theory.md §1), row-wise."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def uniform_tractions(stress, parts) -> dict[str, TractionFn]:
    """Traction callables t = σ·n (docs/theory.md §1) of a uniform stress [xx, yy, xy] on the
    given boundary parts (the callables TractionBoundaryData uses)."""
    s = np.asarray(stress, float).reshape(-1)
    if s.shape != (3,) or not np.all(np.isfinite(s)):
        raise LoadingError(f"uniform stress must be [xx, yy, xy] (three finite numbers), got "
                           f"{stress!r}")
    S = np.array([[s[0], s[2]], [s[2], s[1]]])

    def fn(points, piece, u):
        return piece.normal(np.asarray(u, float)) @ S.T

    return {p: fn for p in parts}


@dataclass
class BoundaryContacts:
    """Contacts where the outside loads the system (index b = 0..K-1).

    grain: the grain of S; partner: the outside grain (≥ 0) or -1 - wall; contact: the network
    contact index (-1 for wall contacts); point r^b; normal n^b (from the grain outwards);
    arm r^b - r^g (minimum image); crossing: where the branch cuts the boundary; load F^b =
    -∫ t ds over the tributary stretch; length: the tributary length; force: f^b on the grain.
    """

    grain: np.ndarray
    partner: np.ndarray
    contact: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    arm: np.ndarray
    crossing: np.ndarray
    load: np.ndarray
    length: np.ndarray
    force: np.ndarray
    chain: np.ndarray | None = None       # boundary loop (domain) or wall index of each
    position: np.ndarray | None = None    # arc length along that chain

    def __len__(self) -> int:
        return len(self.grain)


def _crossings(domain: Domain, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Where segments a → b (a inside Ω) cross ∂Ω: bisection on domain.contains when b is
    outside, else the boundary point nearest to b (a wall contact inside Ω)."""
    out = ~domain.contains(b)
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    for _ in range(50):   # 2^-50 of a branch length: round-off
        mid = 0.5 * (lo + hi)
        ins = domain.contains(a + mid[:, None] * (b - a))
        lo = np.where(ins, mid, lo)
        hi = np.where(ins, hi, mid)
    p = a + (0.5 * (lo + hi))[:, None] * (b - a)
    if (~out).any():
        k, u, _ = domain.locate(b[~out])
        pieces = domain.pieces
        q = np.empty((int((~out).sum()), 2))
        for kk in np.unique(k):
            q[k == kk] = pieces[kk].point(u[k == kk])
        p[~out] = q
    return p


def _tributary_loads(chain: tuple[Piece, ...], s: np.ndarray, closed: bool,
                     tractions: dict[str, TractionFn], ends: tuple[float, float] | None = None):
    """Integrate -t over each point's tributary stretch of a chain of pieces.

    s: arc-length positions (K,) of the points along the chain (from its start). Closed
    chains split cyclically at midpoints; open chains (a wall) run from ``ends``. Returns the
    loads F (K, 2) = -∫ t ds, tributary lengths (K,), and ∮ t ds (2,), ∮ r × t ds, ∮ |t| ds.
    """
    lengths = np.array([p.length for p in chain])
    off = np.concatenate([[0.0], np.cumsum(lengths)])
    P = off[-1]
    K = len(s)
    order = np.argsort(s, kind="stable")
    ss = s[order]
    cuts = 0.5 * (ss[1:] + ss[:-1])
    # where a load jumps or kinks (its breakpoints), so the quadrature stays exact
    jumps = np.array([off[k] + u * lengths[k] for k, piece in enumerate(chain)
                      for u in traction_breakpoints(tractions.get(piece.part), piece)],
                     dtype=float)
    if closed:
        wrap = 0.5 * (ss[-1] + ss[0] + P)
        wrap = wrap - P if wrap >= P else wrap
        lo_end, hi_end = 0.0, P
        bps = np.unique(np.concatenate([off, cuts, [wrap], jumps]))
    else:
        lo_end, hi_end = ends
        wrap = None
        inner = np.concatenate([off, jumps])
        bps = np.unique(np.concatenate([inner[(inner > lo_end) & (inner < hi_end)], cuts,
                                        [lo_end, hi_end]]))
    a, b = bps[:-1], bps[1:]
    keep = b > a
    a, b = a[keep], b[keep]
    mid = 0.5 * (a + b)
    owner = np.searchsorted(cuts, mid)              # rank of the owning point along s
    if closed and K > 1:
        if wrap < ss[0]:
            owner = np.where(mid < wrap, K - 1, owner)
        else:
            owner = np.where(mid > wrap, 0, owner)
    x, w = composite_rule(a, b, _GAUSS)
    kpiece = np.clip(np.searchsorted(off, x, side="right") - 1, 0, len(chain) - 1)
    t = np.zeros((len(x), 2))
    pts = np.zeros((len(x), 2))
    for k, piece in enumerate(chain):
        sel = kpiece == k
        if not sel.any():
            continue
        u = np.clip((x[sel] - off[k]) / lengths[k], 0.0, 1.0)
        pts[sel] = piece.point(u)
        fn = tractions.get(piece.part)
        if fn is not None:
            t[sel] = np.asarray(fn(pts[sel], piece, u), float).reshape(-1, 2)
    if not np.all(np.isfinite(t)):
        raise LoadingError("a traction evaluated to a non-finite value on the boundary")
    sub = np.repeat(np.arange(len(a)), _GAUSS)
    F = np.zeros((K, 2))
    own = order[owner[sub]]
    for d in range(2):
        F[:, d] = -np.bincount(own, weights=w * t[:, d], minlength=K)
    trib = np.bincount(order[owner], weights=b - a, minlength=K)
    net = (w[:, None] * t).sum(0)
    moment = float((w * _cross(pts, t)).sum())
    scale = float((w * np.hypot(t[:, 0], t[:, 1])).sum())
    return F, trib, net, moment, scale


def domain_boundary(net: ContactNetwork, system: np.ndarray, domain: Domain,
                     tractions: dict[str, TractionFn]):
    """Boundary contacts of a domain system: contacts leaving S and wall contacts of S."""
    c = net.packing.centers
    box = net.packing.periodic_box
    i, j = net.pairs[:, 0], net.pairs[:, 1]
    si, sj = system[i], system[j]
    cut = si != sj
    g = np.where(si[cut], i[cut], j[cut])
    h = np.where(si[cut], j[cut], i[cut])
    sign = np.where(si[cut], 1.0, -1.0)              # network normal/branch runs i → j
    nrm = net.normals[cut] * sign[:, None]
    pts = c[g] + minimum_image(net.contact_points[cut] - c[g], box)
    far = c[g] + sign[:, None] * net.branch[cut]
    wsel = system[net.wall_pairs[:, 0]] if len(net.wall_pairs) else np.zeros(0, bool)
    wg = net.wall_pairs[wsel, 0]
    wpts = c[wg] + minimum_image(net.wall_points[wsel] - c[wg], box)
    grain = np.concatenate([g, wg])
    partner = np.concatenate([h, net.wall_pairs[wsel, 1]])
    contact = np.concatenate([np.nonzero(cut)[0], -np.ones(len(wg), np.int64)])
    point = np.concatenate([pts, wpts])
    normal = np.concatenate([nrm, net.wall_normals[wsel]])
    far = np.concatenate([far, wpts])
    if len(grain) == 0:
        raise LoadingError("no contact crosses the domain boundary: the loads have nowhere to "
                           "act (is the domain inside the packing?)")
    cross = _crossings(domain, c[grain], far)
    k, u, _ = domain.locate(cross)
    F = np.zeros((len(grain), 2))
    trib = np.zeros(len(grain))
    chain_of = np.zeros(len(grain), np.int64)
    pos = np.zeros(len(grain))
    net_f, net_m, scale = np.zeros(2), 0.0, 0.0
    first = 0
    for loop_no, chain in enumerate(domain.loops):
        idx = np.arange(first, first + len(chain))
        first += len(chain)
        sel = np.isin(k, idx)
        if not sel.any():
            continue
        off = np.concatenate([[0.0], np.cumsum([p.length for p in chain])])
        s = off[k[sel] - idx[0]] + u[sel] * np.array([chain[q].length for q in k[sel] - idx[0]])
        Fb, tb, nf, nm, sc = _tributary_loads(chain, s, True, tractions)
        F[sel], trib[sel] = Fb, tb
        chain_of[sel], pos[sel] = loop_no, s
        net_f, net_m, scale = net_f + nf, net_m + nm, scale + sc
    check_equilibrium(net_f, net_m, scale, domain.diameter)
    F = _balance_loads(F, point)
    return BoundaryContacts(grain=grain, partner=partner, contact=contact, point=point,
                            normal=normal, arm=point - c[grain], crossing=cross, load=F,
                            length=trib, force=np.zeros_like(F), chain=chain_of, position=pos)


def wall_boundary(net: ContactNetwork, system: np.ndarray, tractions: dict[str, TractionFn],
                  whole_walls: bool = False):
    """Boundary contacts at walls (no domain): each wall is a straight piece spanning its
    contacts (half a spacing beyond the end ones), named by the wall; with ``whole_walls``,
    the wall's full side of the packing's box, so the walls carry the traction's exact
    resultant (a box of four walls then holds exactly the applied stress)."""
    if len(net.wall_pairs) == 0:
        raise LoadingError("the packing has no walls, so without a domain there is no boundary "
                           "to load; give a domain inside the packing")
    c = net.packing.centers
    wg, wk = net.wall_pairs[:, 0], -1 - net.wall_pairs[:, 1]
    F = np.zeros((len(wg), 2))
    trib = np.zeros(len(wg))
    net_f, net_m, scale = np.zeros(2), 0.0, 0.0
    pos = np.zeros(len(wg))
    span = float(np.ptp(c[net.active], axis=0).max())
    for k in np.unique(wk):
        sel = wk == k
        wall = net.packing.walls[k]
        if wall.profiled:
            raise LoadingError(f"wall {wall.name!r} has a profile (its contacts do not lie on "
                               "one line), so it cannot carry a traction by itself; give a "
                               "domain inside the packing ([domain])")
        nin = np.asarray(wall.normal, float) / np.hypot(*wall.normal)
        tau = np.array([nin[1], -nin[0]])          # domain on the left of the walk
        p0 = np.asarray(wall.point, float)
        s = (net.wall_points[sel] - p0) @ tau
        lo, hi = s.min(), s.max()
        gap = (hi - lo) / max(int(sel.sum()) - 1, 1)
        if sel.sum() == 1:
            gap = float(np.mean(np.hypot(*net.branch.T))) if net.N_C else 1.0
        a, b = lo - 0.5 * gap, hi + 0.5 * gap
        if whole_walls and net.packing.box is not None:
            x0, y0, x1, y1 = net.packing.box
            corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) - p0
            on = np.abs(corners @ nin) < 1e-9 * max(x1 - x0, y1 - y0)
            if on.sum() == 2:
                a, b = np.sort(corners[on] @ tau)
        seg = Segment(tuple(p0 + a * tau), tuple(p0 + b * tau), wall.name)
        Fb, tb, nf, nm, sc = _tributary_loads((seg,), s - a, False, tractions,
                                              ends=(0.0, b - a))
        F[sel], trib[sel], pos[sel] = Fb, tb, s
        net_f, net_m, scale = net_f + nf, net_m + nm, scale + sc
    # walls are open pieces that end half a spacing beyond their last contacts, so a uniform
    # stress is balanced only up to that discretisation: allow 5 % and balance it away
    check_equilibrium(net_f, net_m, scale, span, tol=0.05)
    F = _balance_loads(F, net.wall_points)
    return BoundaryContacts(grain=wg, partner=net.wall_pairs[:, 1],
                            contact=-np.ones(len(wg), np.int64), point=net.wall_points,
                            normal=net.wall_normals, arm=net.wall_points - c[wg],
                            crossing=net.wall_points.copy(), load=F, length=trib,
                            force=np.zeros_like(F), chain=wk, position=pos)


def _balance_loads(F: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The discretised loads F^b, balanced exactly: they act at the contact points r^b, not on
    ∂Ω where t was integrated, and the lever-arm offsets would leave a net moment that the
    solve would have to put somewhere."""
    fix = balancing_correction(r, np.ones(len(F)), F.sum(0), float(_cross(r, F).sum()))
    return F + fix.at(r)
