"""Packing source ``dense``: rigid frictional disks at jamming density, with admissible forces.

Inside the premises of the theory (docs/theory.md §9): area fraction near 0.84, compressive
contact forces within the Coulomb cone under the case's load, z close to isostatic.

Construction.
1. Geometry (the standard soft-disk jamming protocol of O'Hern et al. 2003): bidisperse disks
   (half of them ``ratio`` times larger, mean diameter 1) at random positions in a box with
   four walls, at nominal area fraction ``phi`` above jamming; the harmonic overlap energy
   ½ Σ (r_i + r_j - d_ij)²₊ (walls alike) is minimised (FIRE on a Verlet list, see
   :mod:`._jamming`: the same configuration bit for bit on every machine). Overlapping
   pairs are the contacts (overlaps are about 1 % of a diameter; the grains are then taken
   as rigid, contact points in the middle of the overlap, normals along the branch).
2. Forces (a rigid frictional packing's static state): the case's stress is applied through
   the walls as load windows (each run of ``window`` wall contacts carries the resultant
   force and moment of the traction σ·n on its stretch, theory.md §9, and the first moment
   of its tangential part, so the box holds exactly the applied stress; the walls span the
   box's whole sides), and among the
   contact forces that balance every grain (eq. Newton) with every force in the Coulomb cone
   f = a (-n + μτ) + b (-n - μτ), a, b ≥ 0, a vertex of that polytope is taken (linear
   program, HiGHS, random positive costs from ``seed``). At a vertex at most 3 N of the
   a, b are non-zero, so the contacts that carry force form a generalised isostatic network:
   z ≤ 3 + (fully mobilised contacts) / N (about 3.7 at μ = 1; raising μ makes it larger,
   more contacts end on the cone's edge).
3. Thinning (the rigid, high-friction, low-pressure limit, where z → 3): ``sparsify`` rounds
   of reweighted L1 on the normal forces, each a vertex on the previous force-bearing
   contacts, so ever fewer contacts and fewer sliding ones carry the load (z about 3.2).
   Contacts without force are dropped (a rigid contact without force is no contact).
The packing carries these forces (like a DEM result), so [discrete] uses them ("from file").

What the forces are: an admissible-state generator, not a physical force state. Among the
many force states that balance every grain inside the Coulomb cone the LP picks one vertex by
its random costs; a DEM's forces (elastic contacts, a loading history) are another member of
the same set. For generic costs the LP's optimum is unique, so the vertex does not depend on
the solver's path: the dual simplex and the interior-point method land on the same support
and the same forces to 1e-8 (tested). With the machine-independent jamming, a seed gives the
same packing and forces on every machine (tested under other BLAS kernels and SIMD levels).
"""

from __future__ import annotations

import numpy as np

from workbench import Context, PackingSource, Params, hookimpl
from workbench.errors import PackingError
from workbench.grains.boundary_contacts import uniform_tractions, wall_boundary
from workbench.grains.network import build_network
from workbench.grains.packing import Packing, Wall

from ._jamming import jam, norms, overlaps, pairs_within

#: thinning weights: ε of 1/(f_n + ε) as a fraction of the mean f_n, and the extra weight of
#: a contact on the cone's edge (one force component: it adds 1 to z above 3, see below)
EPS = 0.1
SLIDE = 10.0
WALLS = ("bottom", "top", "left", "right")


class DenseParams(Params):
    #: box [Lx, Ly] in mean grain diameters
    size: list[float] = [30.0, 30.0]
    seed: int = 0
    #: nominal area fraction of the soft-disk minimisation (bidisperse jamming ≈ 0.84)
    phi: float = 0.85
    #: diameter ratio of the large to the small disks (half of each)
    ratio: float = 1.4
    #: friction coefficient of the grains and walls
    mu: float = 1.0
    #: the applied stress [xx, yy, xy] (compression positive) carried through the walls
    stress: list[float] = [1.0, 1.0, 0.0]
    #: wall contacts per load window
    window: int = 6
    #: an extra localised load on the top wall: [force, width] (a patch of pressure at the
    #: middle, balanced by the bottom wall, as the point-load probe of theory.md §6 loads a
    #: layer); none by default
    patch: list[float] | None = None
    #: rounds of thinning the force state towards the fewest force-bearing contacts (the
    #: rigid, high-friction, low-pressure limit: z → 3); 0 keeps the first vertex
    sparsify: int = 20


class _Sum:
    """The sum of traction callables on one part (with their breakpoints)."""

    def __init__(self, *fns):
        self.fns = fns

    def __call__(self, points, piece, u):
        return sum(np.asarray(f(points, piece, u), float) for f in self.fns)

    def breakpoints(self, piece):
        return [b for f in self.fns for b in getattr(f, "breakpoints", lambda _p: [])(piece)]


def wall_tractions(stress, L: np.ndarray, patch: list[float] | None) -> dict:
    """Tractions on the four walls: the uniform stress, plus the probe's patch and its
    reaction (workbench.continuum.probe) when a patch is given."""
    t = uniform_tractions(stress, list(WALLS))
    if patch:
        from workbench.continuum import probe
        from workbench.geometry.domain import rectangle

        force, width = patch
        g = probe.geometry(rectangle([0.0, 0.0, float(L[0]), float(L[1])]), "top", width,
                           force, 0.5)
        for part, fn in probe.tractions(None, g).items():
            t[part] = _Sum(t[part], fn)
    return t


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _geometric_packing(x, r, L, mu):
    """All overlapping pairs and wall contacts as a Packing (no forces)."""
    p = pairs_within(x, 2 * float(r.max()))
    dv, dist, ov = overlaps(x, r, p)
    keep = ov > 0                                   # the overlapping pairs are the contacts
    p, dv, dist, ov = p[keep], dv[keep], dist[keep], ov[keep]
    n = dv / dist[:, None]
    cp = x[p[:, 0]] + (r[p[:, 0]] - 0.5 * ov)[:, None] * n
    walls = (Wall("bottom", (0.0, 0.0), (0.0, 1.0)), Wall("top", (0.0, float(L[1])), (0.0, -1.0)),
             Wall("left", (0.0, 0.0), (1.0, 0.0)), Wall("right", (float(L[0]), 0.0), (-1.0, 0.0)))
    ij, pts, nrm = [p], [cp], [n]
    for k, w in enumerate(walls):
        nin = np.array(w.normal)
        d = (x[:, 0] - w.point[0]) * nin[0] + (x[:, 1] - w.point[1]) * nin[1]
        g = np.nonzero(d < r)[0]
        ij.append(np.stack([g, np.full(len(g), -1 - k)], 1))
        pts.append(x[g] - d[g, None] * nin)
        nrm.append(np.tile(-nin, (len(g), 1)))
    return Packing(centers=x, radii=r, contacts=np.concatenate(ij),
                   contact_points=np.concatenate(pts), normals=np.concatenate(nrm),
                   box=(0.0, 0.0, float(L[0]), float(L[1])), walls=walls, mu=mu,
                   provenance={"file": "dense", "mean_overlap": float(ov.mean())})


def _fewest_contacts(A, rhs, y: np.ndarray, rounds: int, rng: np.random.Generator,
                     method: str):
    """Thin a vertex (a, b per contact, rows of ``y``) towards the fewest force-bearing
    contacts: reweighted L1 on the normal forces (each round minimises Σ w_c f_n,c over the
    contacts still carrying force, w_c = 1/(f_n,c + ε)), a standard heuristic for the
    sparsest solution, with sliding contacts (on the cone's edge) weighted more. Every round
    keeps a feasible vertex on a subset of the previous contacts, so balance, compression and
    Coulomb hold throughout; stops when a round drops under 1 % of the contacts. At a vertex
    2 C_inside + C_sliding ≤ 3 N, so fewer contacts and fewer sliding ones bring z towards
    the isostatic 3 (docs/theory.md §9)."""
    from scipy.optimize import linprog

    fn = y.sum(1)
    on = fn > 1e-9 * fn.max()
    for _ in range(rounds):
        cols = np.repeat(np.nonzero(on)[0] * 2, 2) + np.tile([0, 1], int(on.sum()))
        sliding = (y[on] > 1e-9 * fn.max()).sum(1) == 1
        w = (1.0 + SLIDE * sliding) / (fn[on] + EPS * fn[on].mean())
        res = linprog(np.repeat(w, 2) * rng.uniform(0.9, 1.1, len(cols)), A_eq=A[:, cols],
                      b_eq=rhs, bounds=(0, None), method=method)
        if res.status != 0:
            break
        y = np.zeros_like(y)
        y.reshape(-1)[cols] = res.x
        fn = y.sum(1)
        now = fn > 1e-9 * fn.max()
        done = now.sum() > 0.99 * on.sum()
        on = now
        if done:
            break
    return y


def admissible_forces(packing: Packing, tractions: dict, mu: float, window: int,
                      seed: int, sparsify: int = 0, method: str = "highs-ipm"):
    """A vertex of {equilibrated forces in the Coulomb cone, walls loaded by windows}, thinned
    for ``sparsify`` rounds towards the fewest contacts: the (grain-grain, wall) contact masks
    that carry force and the forces on the first grain."""
    import scipy.sparse as sps
    from scipy.optimize import linprog

    from workbench.grains import forces as fm

    net = build_network(packing)
    system = net.active.copy()
    bnd = wall_boundary(net, system, tractions, whole_walls=True)
    c = packing.centers
    gl = -np.ones(net.N, np.int64)
    gl[system] = np.arange(int(system.sum()))
    ns, m, K = int(system.sum()), net.N_C, len(bnd)
    i, j = net.pairs[:, 0], net.pairs[:, 1]
    lb = float(norms(net.branch).mean())
    win = fm._windows(bnd, window)
    nw = int(win.max()) + 1
    rb = c[bnd.grain] + bnd.arm
    cnt = np.bincount(win, minlength=nw)
    lev = rb - np.stack([np.bincount(win, rb[:, d], nw) / cnt for d in range(2)], 1)[win]
    nn = net.normals
    nb = bnd.normal / norms(bnd.normal)[:, None]
    tw = np.stack([-nb[:, 1], nb[:, 0]], 1)                         # along the wall
    ai, aj = net.contact_points - c[i], net.contact_points - c[j]
    rows, cols, vals = [], [], []
    gi, gj, gb, wr = gl[i], gl[j], gl[bnd.grain], 3 * ns + 3 * win
    for s, sgn in ((0, 1.0), (1, -1.0)):
        e = -nn + sgn * mu * np.stack([-nn[:, 1], nn[:, 0]], 1)     # force on i per unit
        col = 2 * np.arange(m) + s
        rows += [3 * gi, 3 * gi + 1, 3 * gi + 2, 3 * gj, 3 * gj + 1, 3 * gj + 2]
        cols += [col] * 6
        vals += [e[:, 0], e[:, 1], _cross(ai, e) / lb, -e[:, 0], -e[:, 1], -_cross(aj, e) / lb]
        eb = -nb + sgn * mu * np.stack([-nb[:, 1], nb[:, 0]], 1)
        colb = 2 * m + 2 * np.arange(K) + s
        rows += [3 * gb, 3 * gb + 1, 3 * gb + 2, wr, wr + 1, wr + 2]
        cols += [colb] * 6
        vals += [eb[:, 0], eb[:, 1], _cross(bnd.arm, eb) / lb, eb[:, 0], eb[:, 1],
                 _cross(lev, eb) / lb]
        # the first moment of the tangential forces along the window, Σ (s - s̄) f_t: free
        # under resultant and moment alone, it shifts the box's mean stress (σ = (1/A) Σ r⊗f
        # over the walls) by self-equilibrated wall friction; prescribed like the others
        rows.append(3 * ns + 3 * nw + win)
        cols.append(colb)
        vals.append(np.einsum("kd,kd->k", lev, tw) * np.einsum("kd,kd->k", eb, tw) / lb)
    A = sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(3 * ns + 4 * nw, 2 * m + 2 * K))
    rhs = np.zeros(A.shape[0])
    for d in range(2):
        rhs[3 * ns + 3 * np.arange(nw) + d] = np.bincount(win, bnd.load[:, d], nw)
    rhs[3 * ns + 3 * np.arange(nw) + 2] = np.bincount(win, _cross(lev, bnd.load), nw) / lb
    rhs[3 * ns + 3 * nw:] = np.bincount(win, np.einsum("kd,kd->k", lev, tw)
                                        * np.einsum("kd,kd->k", bnd.load, tw), nw) / lb
    rng = np.random.default_rng(seed)
    res = linprog(rng.uniform(0.5, 1.5, A.shape[1]), A_eq=A, b_eq=rhs, bounds=(0, None),
                  method=method)
    if res.status != 0:
        raise PackingError(f"dense: no compressive force state within the Coulomb cone (μ = "
                           f"{mu}) carries this load on this packing ({res.message}); raise "
                           "mu or make the load less deviatoric")
    y = _fewest_contacts(A, rhs, res.x.reshape(-1, 2), sparsify, rng, method)
    tol = 1e-9 * float(y.max())
    big = (y > tol) & (y > 0)
    y = np.where(big, y, 0.0)

    def force(yy, n):
        t = np.stack([-n[:, 1], n[:, 0]], 1)
        return (-(yy[:, 0] + yy[:, 1]))[:, None] * n + (mu * (yy[:, 0] - yy[:, 1]))[:, None] * t

    fg, fw = force(y[:m], nn), force(y[m:], nb)
    mobilised = int((big[:, 0] ^ big[:, 1]).sum())
    return net, bnd, big[:m].any(1), big[m:].any(1), fg, fw, mobilised


def jammed_geometry(p: DenseParams) -> Packing:
    """The seed's jammed configuration with every overlapping pair as a contact (no forces)."""
    L = np.asarray(p.size, float)
    if L.shape != (2,) or np.any(L < 8):
        raise PackingError(f"dense: size must be [Lx, Ly] ≥ 8 diameters, got {p.size}")
    if not (0.6 < p.phi < 0.95 and p.ratio >= 1 and p.mu > 0 and p.window >= 3
            and p.sparsify >= 0):
        raise PackingError("dense: need 0.6 < phi < 0.95, ratio ≥ 1, mu > 0, window ≥ 3, "
                           "sparsify ≥ 0")
    rng = np.random.default_rng(p.seed)
    d2 = 0.5 * (1 + p.ratio ** 2) / (0.5 * (1 + p.ratio)) ** 2     # <d²> at <d> = 1
    n = int(round(p.phi * L.prod() / (np.pi / 4 * d2)))
    d = np.where(np.arange(n) % 2 == 0, 1.0, p.ratio)
    r = 0.5 * rng.permutation(d / d.mean())
    return _geometric_packing(jam(L, r, rng), r, L, p.mu)


def make_dense(p: DenseParams | None = None, **kw) -> Packing:
    p = p or DenseParams.model_validate(kw)
    geo = jammed_geometry(p)
    x, r, L, n = geo.centers, geo.radii, np.asarray(p.size, float), len(geo.radii)
    if p.patch is not None and (len(p.patch) != 2 or not (p.patch[0] > 0 < p.patch[1])):
        raise PackingError(f"dense: patch must be [force, width] > 0, got {p.patch}")
    tr = wall_tractions(p.stress, L, p.patch)
    net, bnd, act, wact, fg, fw, mob = admissible_forces(geo, tr, p.mu, p.window, p.seed,
                                                         p.sparsify)
    ij = np.concatenate([net.pairs[act], np.stack([bnd.grain[wact], bnd.partner[wact]], 1)])
    pts = np.concatenate([net.contact_points[act], bnd.point[wact]])
    nrm = np.concatenate([net.normals[act], bnd.normal[wact]])
    f = np.concatenate([fg[act], fw[wact]])
    used = np.zeros(n, bool)
    used[ij[:, 0]] = True
    used[ij[ij[:, 1] >= 0, 1]] = True
    prov = {"source": "dense", "params": p.model_dump(), "file": "dense",
            "area_fraction": float(np.pi * (r ** 2).sum() / L.prod()),
            "mean_overlap": geo.provenance["mean_overlap"], "contacts_geometric": int(net.N_C),
            "z_geometric": float(net.summary()["z_mean"]),
            "z_force_bearing": float((2 * act.sum() + wact.sum()) / used.sum()),
            "fully_mobilised_contacts": mob, "force_bearing_grains": int(used.sum())}
    return Packing(centers=x, radii=r, contacts=ij, contact_points=pts, normals=nrm, forces=f,
                   box=geo.box, walls=geo.walls, mu=p.mu, provenance=prov)


class DenseSource(PackingSource):
    name = "dense"
    description = ("jammed bidisperse disks in a walled box with an admissible (compressive, "
                   "Coulomb) force state under a wall stress: a vertex of the force polytope, "
                   "an admissible-state generator rather than a physical force state")
    Params = DenseParams

    def load(self, params: DenseParams, context: Context) -> Packing:
        return make_dense(params)


@hookimpl
def stressgeo_packing_sources():
    return [DenseSource]
