"""The contact network of a packing and its loops (docs/theory.md §2).

From a :class:`~workbench.grains.packing.Packing` this module builds the force-bearing contact
network: contacts from geometry when the packing lists none (else the listed entries that are
real contacts, :mod:`.contact_filter`), rattlers removed iteratively, and the loops (voids)
found as the bounded faces of a planar subgraph by a half-edge walk sorted by angle. Contacts
carry force whatever the geometry: every one is kept for z, the forces and the contact fabric;
where branch lines cross (sticky grains, large overlaps) or one grain pair touches twice
(clumps), the loops are built on the planar subgraph of :mod:`.planar_graph` and what it left
out is reported with the grains' ids. Periodic boxes are treated as a torus: branch vectors are
minimum images, loops are walked in unwrapped coordinates and Euler's formula reads
``N_C = N_L + N_RG`` for the loop graph's contacts.

Everything is vectorised: the only Python loops run over rattler-removal rounds and over the
``log2(longest face)`` rounds of pointer jumping, each of which advances all half-edges at once.

Conventions (docs/theory.md §2): ``N_C`` counts grain–grain contacts of force-bearing grains
(wall contacts are counted separately as ``N_C_wall`` and enter the rattler criterion and
``z_mean``), ``N_L`` the bounded faces of the loop graph (its ``N_C_loops`` contacts),
``N_RG`` the force-bearing grains. A packing in which no grain carries force is refused with
the counts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.errors import PackingError
from workbench.geometry.periodic import NeighbourSearch, minimum_image
from workbench.grains import contact_filter as cf
from workbench.grains.chains import chain_sums
from workbench.grains.packing import Packing, contact_offset
from workbench.grains.planar_graph import find_crossings, loop_graph

__all__ = ["ContactNetwork", "build_network", "find_crossings"]


def contacts_from_geometry(packing: Packing, tolerance: float) -> tuple[np.ndarray, np.ndarray,
                                                                         np.ndarray]:
    """Disk contacts from centres and radii: pairs with ``d ≤ (r_i + r_j)(1 + tolerance)``
    (gap tolerance as a fraction of the radius sum; overlaps always count), and wall contacts
    within ``r (1 + tolerance)`` of a wall. Returns pairs (M, 2) (j < 0 = wall -1-j), contact
    points and normals (from i towards j, or towards the wall)."""
    if packing.radii is None:
        raise PackingError(f"{packing.provenance.get('file', 'packing')}: the packing lists no "
                           "contacts and no radii, so contacts cannot be found from geometry")
    c, r = packing.centers, packing.radii
    box = packing.periodic_box
    reach = 2.0 * r.max() * (1.0 + tolerance)
    pairs = NeighbourSearch(c, box, reach).pairs(reach)
    i, j = pairs[:, 0], pairs[:, 1]
    d = minimum_image(c[j] - c[i], box)
    dist = np.hypot(d[:, 0], d[:, 1])
    keep = dist <= (r[i] + r[j]) * (1.0 + tolerance)
    i, j, d, dist = i[keep], j[keep], d[keep], dist[keep]
    n = d / dist[:, None]
    points = c[i] + contact_offset(d, r[i], r[j])
    out_pairs, out_pts, out_n = [np.stack([i, j], 1)], [points], [n]
    for k, w in enumerate(packing.walls):
        if w.profiled:      # no line to measure a gap from: only its listed contacts count
            continue
        wn = np.asarray(w.normal, float)
        wn = wn / np.hypot(*wn)
        h = (c - np.asarray(w.point, float)) @ wn
        g = np.nonzero(h <= r * (1.0 + tolerance))[0]
        out_pairs.append(np.stack([g, np.full(len(g), -1 - k)], 1))
        out_pts.append(c[g] - h[g, None] * wn)
        out_n.append(np.tile(-wn, (len(g), 1)))
    return (np.concatenate(out_pairs).astype(np.int64), np.concatenate(out_pts),
            np.concatenate(out_n))


@dataclass
class ContactNetwork:
    """The force-bearing contact network and its loops.

    Contact arrays (grain–grain contacts among force-bearing grains; index c = 0..N_C-1):
    ``pairs`` (N_C, 2) original grain indices, ``branch`` ℓ^c = r^j - r^i (minimum image),
    ``contact_points`` r^c (wrapped into the box when periodic), ``normals`` n^c (i → j).
    Loops (ℓ = 0..N_L-1), in CSR form over their contacts: ``loop_ptr`` (N_L+1,),
    ``loop_contacts`` (entries,) contact indices, ``loop_t`` (entries, 2) t^c_ℓ = r^c - r^ℓ;
    ``loop_centers`` r^ℓ (N_L, 2), ``loop_z`` z^ℓ, ``loop_area`` (area of the polygon of grain
    centres) and ``loop_sum`` S^ℓ = Σ_c t t (N_L, 2, 2), so that F^ℓ = S^ℓ / z^ℓ;
    ``loop_sides`` (entries,) +1 where the loop lies left of its contact's branch i → j (the
    half-edge i → j bounds it), -1 where right: the orientation loop potentials need (§9).
    """

    packing: Packing
    active: np.ndarray            # (N,) bool: force-bearing grains
    degree: np.ndarray            # (N,) contacts per grain after rattler removal, walls included
    pairs: np.ndarray
    branch: np.ndarray
    contact_points: np.ndarray
    normals: np.ndarray
    wall_pairs: np.ndarray        # (K, 2): grain, wall index (as in Packing: -1 - wall)
    wall_points: np.ndarray
    wall_normals: np.ndarray
    loop_ptr: np.ndarray
    loop_contacts: np.ndarray
    loop_t: np.ndarray
    loop_centers: np.ndarray
    loop_z: np.ndarray
    loop_area: np.ndarray
    loop_sum: np.ndarray
    n_components: int
    n_outer_faces: int
    n_noncontractible: int
    crossings_found: np.ndarray   # (K, 2) contact pairs (indices into the input contact list)
    crossings_dropped: int        # contacts left out of the loop graph for a crossing
    rattler_rounds: int
    boundary_length: float = 0.0   # total length of the faces that are not loops
    loop_sides: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    #: (N_C,) bool: the contact is an edge of the planar loop graph (None: all are)
    in_loops: np.ndarray | None = None

    # ------------------------------------------------------------------ counts
    @property
    def periodic(self) -> bool:
        return any(self.packing.periodic)

    @property
    def N(self) -> int:
        return self.packing.n_grains

    @property
    def N_RG(self) -> int:
        return int(self.active.sum())

    @property
    def N_C(self) -> int:
        return len(self.pairs)

    @property
    def N_C_loops(self) -> int:
        """Contacts of the planar subgraph the loops are the faces of."""
        return self.N_C if self.in_loops is None else int(self.in_loops.sum())

    @property
    def N_L(self) -> int:
        return len(self.loop_z)

    @property
    def loop_fabric(self) -> np.ndarray:
        """F^ℓ = (1/z^ℓ) Σ_c t^c_ℓ t^c_ℓ per loop, (N_L, 2, 2) (docs/theory.md §3)."""
        return self.loop_sum / self.loop_z[:, None, None]

    @property
    def euler_expected(self) -> int:
        """N_C_loops predicted by Euler's formula: N_L + N_RG - (components) on the plane (one
        outer face per component); N_L + N_RG on a torus (one spanning component)."""
        if self.periodic:
            return self.N_L + self.N_RG
        return self.N_L + self.N_RG - self.n_components

    @property
    def euler_ok(self) -> bool:
        return self.N_C_loops == self.euler_expected

    @property
    def z_mean(self) -> float:
        """z̄ = 2 N_C / N_RG, wall contacts counted once each (docs/theory.md §2)."""
        n = self.N_RG
        return float((2 * self.N_C + len(self.wall_pairs)) / n) if n else 0.0

    def region_area(self) -> float:
        """Area the force-bearing network covers: the box on a torus (the loops tile it);
        otherwise the loops' total area plus a strip of half a mean branch length along the
        faces that are not loops (outer boundaries, the free edges of a periodic strip). This
        ignores empty parts of a container (a pile in a tall box), unlike the box area."""
        b = self.packing.box
        if b is not None and all(self.packing.periodic):
            return float((b[2] - b[0]) * (b[3] - b[1]))
        if self.N_C == 0:
            return 0.0
        lbar = float(np.hypot(self.branch[:, 0], self.branch[:, 1]).mean())
        return float(self.loop_area.sum() + 0.5 * lbar * self.boundary_length)

    def number_density(self) -> float:
        """φ_n: force-bearing grains per unit area (used for the kernel width from M)."""
        a = self.region_area()
        if a <= 0:
            raise PackingError(f"cannot compute the number density: the {self.N_RG} "
                               "force-bearing grains enclose no loop and cover no area")
        return self.N_RG / a

    def grain_diameter(self, unit: str = "mean-diameter") -> tuple[float, str]:
        """The grain diameter d in packing length units (the length unit of docs/theory.md §1)
        and what it is: 2<r> of the force-bearing disks (or 2 min r with ``unit =
        "small-diameter"``), or the mean branch length for grains without radii."""
        pk = self.packing
        if pk.radii is not None:
            r = pk.radii[self.active] if self.active.any() else pk.radii
            if unit == "small-diameter":
                return float(2 * r.min()), "small-grain diameter (2 min r)"
            return float(2 * r.mean()), "mean grain diameter (2 <r>)"
        b = np.hypot(self.branch[:, 0], self.branch[:, 1])
        return (float(b.mean()) if len(b) else 1.0), "mean branch length (no radii)"

    def summary(self) -> dict:
        """The numbers the report's ``network`` section carries."""
        sizes, counts = np.unique(self.loop_z, return_counts=True)
        return {
            "N": self.N, "N_RG": self.N_RG, "x0": float(1.0 - self.N_RG / self.N),
            "N_C": self.N_C, "N_C_wall": int(len(self.wall_pairs)), "N_L": self.N_L,
            "z_mean": self.z_mean, "euler_ok": bool(self.euler_ok),
            "euler": {"N_C": self.N_C_loops, "expected": self.euler_expected,
                      "formula": "N_C = N_L + N_RG" if self.periodic
                      else "N_C = N_L + N_RG - components",
                      "components": self.n_components, "outer_faces": self.n_outer_faces,
                      "noncontractible_faces": self.n_noncontractible},
            "loop_size_histogram": {str(int(s)): int(k) for s, k in zip(sizes, counts,
                                                                        strict=True)},
            "crossings": {"found": int(len(self.crossings_found)),
                          "dropped": 0, "left_out_of_loops": int(self.crossings_dropped),
                          "examples": self.info.get("crossing_examples", [])},
            "N_C_loops": self.N_C_loops,
            "rattler_rounds": self.rattler_rounds,
            "periodic": list(self.packing.periodic),
            **{k: v for k, v in self.info.items() if k != "crossing_examples"},
        }


def _remove_rattlers(n: int, i: np.ndarray, j: np.ndarray, wall_grain: np.ndarray,
                     min_contacts: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Iteratively drop grains with fewer than ``min_contacts`` contacts (docs/theory.md §2: a
    frictional grain needs ≥ 2 to carry force; wall contacts count). Returns the active mask,
    masks of surviving grain–grain and wall contacts, and the number of rounds."""
    active = np.ones(n, bool)
    keep = np.ones(len(i), bool)
    wkeep = np.ones(len(wall_grain), bool)
    rounds = 0
    while True:
        deg = (np.bincount(i[keep], minlength=n) + np.bincount(j[keep], minlength=n)
               + np.bincount(wall_grain[wkeep], minlength=n))
        drop = active & (deg < min_contacts)
        if not drop.any():
            break
        rounds += 1
        active &= ~drop
        keep &= active[i] & active[j]
        wkeep &= active[wall_grain]
    return active, keep, wkeep, rounds



def _distinct_contacts(n: int, gi: np.ndarray, gj: np.ndarray, off: np.ndarray | None,
                       b: np.ndarray) -> tuple[np.ndarray, int]:
    """Indices of the distinct contacts (the first of each) and how many entries repeated one:
    an entry repeats a contact when it names the same grain pair (in either order) and, when
    contact points are known, the same point (two clumps touching twice are two contacts)."""
    if len(gi) == 0:
        return np.zeros(0, np.int64), 0
    key = np.minimum(gi, gj) * n + np.maximum(gi, gj)
    cols = [key]
    if off is not None:        # the contact point relative to the pair's lower grain
        rel = np.where((gi <= gj)[:, None], off, off - b)
        blen = np.hypot(b[:, 0], b[:, 1])[:, None]
        q = np.round(rel / (1e-6 * blen)).astype(np.int64)
        cols += [q[:, 0], q[:, 1]]
    _, first = np.unique(np.stack(cols, 1), axis=0, return_index=True)
    first = np.sort(first)
    return first, len(gi) - len(first)


def _no_force_message(src: str, n: int, listed: int | None, contacts: int, walls: int,
                      min_contacts: int) -> str:
    """One message for a packing in which no grain carries force, with the counts."""
    had = (f"{listed} contact entries listed, {contacts + walls} of them contacts "
           f"({contacts} between grains, {walls} with walls)" if listed is not None
           else f"{contacts} contacts between grains and {walls} with walls found from the "
                "geometry")
    return (f"{src}: no grain carries force: {n} grains, {had}; no grain keeps "
            f"{min_contacts} or more contacts once grains with fewer are removed as rattlers. "
            "Is this frame an insertion or a packing in flight? Pick a frame at rest (frame = "
            "...), or check the contact rule in the report's network.dropped_entries")


def _loops(f: dict, bb: np.ndarray, box) -> dict:
    """The loops (bounded contractible faces) of the face walk, in CSR form over their
    half-edges, with t^c_ℓ, z^ℓ, S^ℓ and the orientation of each incidence."""
    label, nf = f["label"], f["nf"]
    scale = float(np.median(np.hypot(bb[:, 0], bb[:, 1]))) if len(bb) else 1.0
    contractible = np.hypot(*f["closure"].T) < 1e-6 * scale * np.maximum(f["size"], 1)
    bounded = contractible & (f["area"] > 0)
    # loops: CSR over the half-edges of the bounded faces (grouped by loop; the order inside
    # a loop is not the walk order, which the fabrics do not need)
    new_id = -np.ones(nf, np.int64)
    new_id[bounded] = np.arange(int(bounded.sum()))
    lab = new_id[label]
    he = np.nonzero(lab >= 0)[0]
    he = he[np.argsort(lab[he], kind="stable")]
    lab_he = lab[he]
    nl = int(bounded.sum())
    z = np.bincount(lab_he, minlength=nl)
    cp = f["cp"][he]
    centre = np.stack([np.bincount(lab_he, weights=cp[:, k], minlength=nl) for k in range(2)],
                      1) / np.maximum(z, 1)[:, None]
    t = cp - centre[lab_he]
    S = np.zeros((nl, 2, 2))
    for a in range(2):
        for d in range(2):
            S[:, a, d] = np.bincount(lab_he, weights=t[:, a] * t[:, d], minlength=nl)
    if box is not None:   # wrap loop centres into the box
        centre = box.wrap(centre)
    return {"ptr": np.concatenate([[0], np.cumsum(z)]).astype(np.int64),
            "contact": f["contact"][he], "t": t, "centre": centre, "z": z,
            "area": f["area"][bounded], "S": S,
            "n_outer": int(np.sum(contractible & (f["area"] <= 0))),
            "n_noncontr": int(np.sum(~contractible)),
            "boundary_length": float(f["perimeter"][~bounded].sum()) if nf else 0.0,
            "sides": np.where(he % 2 == 0, 1, -1)}


def _wall_geometry(packing: Packing, ij: np.ndarray, wall: np.ndarray, pts, nrm):
    """Contact points and normals (grain towards wall) of the wall contacts."""
    c = packing.centers
    wg, wk = ij[wall, 0], -1 - ij[wall, 1]
    if pts is not None:
        wpts = pts[wall]
    else:   # project the centre on the wall line
        wp = np.array([w.point for w in packing.walls], float).reshape(-1, 2)
        wn = np.array([w.normal for w in packing.walls], float).reshape(-1, 2)
        wn = wn / np.hypot(wn[:, 0], wn[:, 1])[:, None] if len(wn) else wn
        h = np.einsum("kd,kd->k", c[wg] - wp[wk], wn[wk]) if len(wg) else np.zeros(0)
        wpts = c[wg] - h[:, None] * wn[wk] if len(wg) else np.zeros((0, 2))
    if nrm is not None:
        return wpts, nrm[wall]
    dv = wpts - c[wg]
    return wpts, dv / np.maximum(np.hypot(dv[:, 0], dv[:, 1]), 1e-300)[:, None]


def _faces(n: int, i: np.ndarray, j: np.ndarray, b: np.ndarray, off_i: np.ndarray,
           centers: np.ndarray):
    """Faces of the planar embedding by the half-edge walk.

    Half-edge 2c runs i→j, 2c+1 runs j→i. Around each grain the outgoing half-edges are sorted
    by angle; the face to the left of h = u→v continues with the outgoing half-edge at v that
    comes just clockwise of the twin v→u. Bounded faces are then walked counter-clockwise
    (positive area), outer faces clockwise. Positions along a face are accumulated from branch
    vectors by pointer jumping, so faces are unwrapped on a torus.
    """
    m = len(i)
    H = 2 * m
    org = np.empty(H, np.int64)
    org[0::2], org[1::2] = i, j
    vec = np.empty((H, 2))
    vec[0::2], vec[1::2] = b, -b
    cp_off = np.empty((H, 2))              # origin grain → contact point
    cp_off[0::2], cp_off[1::2] = off_i, off_i - b
    ang = np.arctan2(vec[:, 1], vec[:, 0])
    order = np.lexsort((ang, org))
    pos = np.empty(H, np.int64)
    pos[order] = np.arange(H)
    deg = np.bincount(org, minlength=n)
    start = np.concatenate([[0], np.cumsum(deg)[:-1]])
    twin = np.arange(H) ^ 1
    t = twin
    k = pos[t] - start[org[t]]                      # rank of the twin around its origin
    prev = start[org[t]] + (k - 1) % deg[org[t]]    # just clockwise of the twin
    nxt = order[prev]
    # faces = cycles of the permutation nxt
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(H), (np.arange(H), nxt)), shape=(H, H))
    nf, label = connected_components(g, directed=True, connection="weak")
    by = np.argsort(label, kind="stable")
    first = np.ones(H, bool)
    first[1:] = label[by][1:] != label[by][:-1]
    root = np.empty(nf, np.int64)
    root[label[by][first]] = by[first]             # smallest half-edge of each face
    # list ranking: S[h] = Σ vec over h, nxt(h), ... up to the half-edge before the root
    ptr = np.where(np.isin(nxt, root), -1, nxt)   # the list of each face ends before its root
    S = chain_sums(vec, ptr)
    rt = root[label]
    closure = S[rt]                                 # Σ vec over the whole face
    P = closure - S                                 # origin of h relative to the root's origin
    start_pos = centers[org[rt]]
    origin = start_pos + P                          # unwrapped origin positions
    area2 = np.bincount(label, weights=P[:, 0] * vec[:, 1] - P[:, 1] * vec[:, 0],
                        minlength=nf)
    size = np.bincount(label, minlength=nf)
    perimeter = np.bincount(label, weights=np.hypot(vec[:, 0], vec[:, 1]), minlength=nf)
    return dict(label=label, nf=nf, size=size, area=0.5 * area2, closure=closure[root],
                perimeter=perimeter,
                origin=origin, cp=origin + cp_off, contact=np.arange(H) // 2)


def build_network(packing: Packing, *, tolerance: float = 1e-6, min_contacts: int = 2,
                  crossings: str = "drop", gap_tolerance: float = cf.GAP_TOLERANCE
                  ) -> ContactNetwork:
    """Build the force-bearing contact network of a packing and its loops (docs/theory.md §2).

    tolerance: gap tolerance for contacts from geometry (fraction of the radius sum), used only
    when the packing lists no contacts. min_contacts: the rattler threshold (2 for frictional
    grains, docs/theory.md §2). crossings: ``"drop"`` leaves the longer branch line of every
    crossing pair out of the loop graph (the contact stays, and is reported), ``"error"``
    refuses a non-planar network. gap_tolerance: listed entries that are not real contacts
    (forces below the noise floor; without forces, a gap above this fraction of the radius
    sum) are dropped and counted (:mod:`.contact_filter`).
    """
    if crossings not in ("drop", "error"):
        raise PackingError(f"crossings must be 'drop' or 'error', got {crossings!r}")
    if min_contacts < 1:
        raise PackingError(f"min_contacts must be ≥ 1, got {min_contacts}")
    src = packing.provenance.get("file", "packing")
    n = packing.n_grains
    c = packing.centers
    box = packing.periodic_box
    listed = None
    if packing.contacts is None:
        ij, pts, nrm = contacts_from_geometry(packing, tolerance)
        origin = "geometry"
        entries = {}
    else:
        listed = len(packing.contacts)
        keep, rule = cf.real_contacts(packing, box, gap_tolerance=gap_tolerance)
        packing = cf.keep_entries(packing, keep)
        entries = {"dropped_entries": cf.dropped_entries(packing, rule)}
        ij, pts, nrm = packing.contacts, packing.contact_points, packing.normals
        origin = "packing"
    wall = ij[:, 1] < 0
    gi, gj = ij[~wall, 0], ij[~wall, 1]
    b = minimum_image(c[gj] - c[gi], box)
    blen = np.hypot(b[:, 0], b[:, 1])
    if np.any(blen == 0):
        k = int(np.argmax(blen == 0))
        raise PackingError(f"{src}: contact between grains {gi[k]} and {gj[k]} has zero branch "
                           "vector (coincident centres)")
    if pts is None:
        r = packing.radii
        gpts = c[gi] + contact_offset(b, None if r is None else r[gi],
                                      None if r is None else r[gj])
    else:
        gpts = pts[~wall]
    gn = b / blen[:, None] if nrm is None else nrm[~wall]
    off_i = minimum_image(gpts - c[gi], box)
    idx, ndup = _distinct_contacts(n, gi, gj, None if pts is None else off_i, b)
    idx_all = idx
    # the planar subgraph the loops are the faces of; every contact stays in the network
    try:
        lg = loop_graph(c, gi[idx], gj[idx], b[idx], box, crossings)
    except ValueError as exc:
        a, d = idx[np.asarray(exc.args[0])]
        raise PackingError(
            f"{src}: pairs of branch vectors cross (the contact network is not planar), e.g. "
            f"contacts ({gi[a]}, {gj[a]}) and ({gi[d]}, {gj[d]})") from None
    wall_grain = ij[wall, 0]
    active, keep, wkeep, rounds = _remove_rattlers(n, gi[idx], gj[idx], wall_grain,
                                                   min_contacts)
    if not active.any():
        raise PackingError(_no_force_message(src, n, listed, len(gi), int(wall.sum()),
                                             min_contacts))
    in_loops = lg.keep[keep]
    idx = idx[keep]
    i, j, bb = gi[idx], gj[idx], b[idx]
    degree = (np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
              + np.bincount(wall_grain[wkeep], minlength=n))
    li = np.flatnonzero(in_loops)            # loop-graph edge e is contact li[e]
    loops = _loops(_faces(n, i[li], j[li], bb[li], off_i[idx][li], c), bb[li], box)
    if box is not None:   # wrap contact points into the box
        gpts = box.wrap(gpts)
    wpts, wnrm = _wall_geometry(packing, ij, wall, pts, nrm)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    comp_graph = coo_matrix((np.ones(len(li)), (i[li], j[li])), shape=(n, n))
    _, comp_label = connected_components(comp_graph, directed=False)
    n_components = int(len(np.unique(comp_label[active])))
    ids = packing.provenance.get("ids")
    name = (lambda k: int(ids[k])) if ids is not None and len(ids) == n else int
    cross = idx_all[lg.crossings] if len(lg.crossings) else np.zeros((0, 2), np.int64)
    info = {"contacts_from": origin, "duplicate_contacts": int(ndup), **entries,
            "crossing_examples": [[[name(gi[a]), name(gj[a])], [name(gi[d]), name(gj[d])]]
                                  for a, d in cross[:5]]}
    survivors = np.flatnonzero(keep)
    n_cross = int(np.isin(survivors, lg.crossing_out).sum())
    n_rep = int(np.isin(survivors, lg.repeats).sum())
    out_c = ~in_loops
    if out_c.any():
        shown = ", ".join(f"({name(a)}, {name(d)})"
                          for a, d in zip(i[out_c][:5], j[out_c][:5], strict=True))
        info["warnings"] = [
            f"{int(out_c.sum())} of {len(i)} contacts are left out of the loops ({n_cross} "
            f"whose branch lines cross others', {n_rep} that repeat a grain pair); they are "
            f"kept for z, the forces and the contact fabric. Grain ids: {shown}"
            f"{', ...' if out_c.sum() > 5 else ''}"]
    return ContactNetwork(
        packing=packing, active=active, degree=degree, pairs=np.stack([i, j], 1), branch=bb,
        contact_points=gpts[idx], normals=gn[idx],
        wall_pairs=ij[wall][wkeep], wall_points=wpts[wkeep], wall_normals=wnrm[wkeep],
        loop_ptr=loops["ptr"], loop_contacts=li[loops["contact"]], loop_t=loops["t"],
        loop_centers=loops["centre"], loop_z=loops["z"], loop_area=loops["area"],
        loop_sum=loops["S"], n_components=n_components, n_outer_faces=loops["n_outer"],
        n_noncontractible=loops["n_noncontr"], crossings_found=cross, crossings_dropped=n_cross,
        rattler_rounds=rounds, boundary_length=loops["boundary_length"],
        loop_sides=loops["sides"], info=info, in_loops=None if in_loops.all() else in_loops)
