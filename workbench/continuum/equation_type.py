"""The equation's type, certified: where F is definite, degenerate or indefinite (§6).

The type of Δ(F:∇∇ψ) = 0 at a point is set by its principal symbol |k|² (k·F·k): elliptic
where F is definite, degenerate (parabolic) where F has a zero eigenvalue, of composite type
where F is indefinite. The case's type is ``elliptic`` only if F is definite on the whole
closed domain, so a sample grid alone is not enough: a zero of λmin on a line the grid never
meets, or a negative disk smaller than a grid cell, would be missed. :func:`certify`
therefore

1. samples the ratio ρ = λmin/λmax on the verdict's grid and on the boundary,
2. minimises ρ and λmin/S (S the largest |λ| of the field, so that an F vanishing
   isotropically is found too) locally from the smallest samples, with scipy's L-BFGS-B (all
   starts in one vectorised call, the gradient from ∂F when the field has it) inside Ω and
   along each boundary piece,
3. measures the area of a non-definite region on sub-cells of the cells around it
   (nondefinite_area.py).

A point is degenerate where |ρ| ≤ tolerance or F itself vanishes (|λ| ≤ tolerance·S), and
negative where ρ < -tolerance. The same certificate decides the verdict and whether a
backend accepts the fabric (:func:`require_elliptic`): they can never disagree.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from workbench.continuum.fabric import FabricField, FabricSample, eigenvalues
from workbench.continuum.nondefinite_area import measure_region
from workbench.errors import FabricError
from workbench.geometry.domain import Domain

__all__ = ["TypeCertificate", "certify", "require_elliptic", "remember", "point_ratio",
           "type_reason",
           "DEFINITE_TOLERANCE", "NEAR_DEGENERATE"]

#: default tolerance on λmin/λmax below which F counts as degenerate
DEFINITE_TOLERANCE = 1e-9
#: an elliptic fabric with min λmin/λmax below this is reported with a warning
NEAR_DEGENERATE = 1e-3
#: local minimisations started per objective inside Ω, and along the boundary
STARTS = 8
BOUNDARY_STARTS = 6
#: boundary samples per piece when the caller gives none
BOUNDARY_SAMPLES = 257


@dataclass(frozen=True)
class TypeCertificate:
    """The type of the equation on a domain and the numbers behind it."""

    type: str                     # "elliptic" | "degenerate" | "mixed"
    tolerance: float
    min_eigenvalue_ratio: float   # min over the domain (samples and local minima) of ρ
    min_point: tuple[float, float]
    min_eigenvalue: float
    max_eigenvalue: float
    negative_area_fraction: float
    degenerate_area_fraction: float
    where: dict | None = None     # the non-definite set: points, bbox, centroid, area
    warning: str | None = None
    search: dict = field(default_factory=dict)

    @property
    def accepts(self) -> bool:
        """What a backend accepts: the clamped problem is well posed only where F is
        definite on the whole closed domain."""
        return self.type == "elliptic"

    def reason(self) -> str:
        """The type in one sentence, with the numbers that decided it."""
        return type_reason(self.as_dict())

    @classmethod
    def from_dict(cls, numbers: dict) -> TypeCertificate:
        """The certificate from its report numbers (as_dict)."""
        fields = {k: numbers.get(k) for k in cls.__dataclass_fields__}
        fields["min_point"] = tuple(fields["min_point"] or (float("nan"), float("nan")))
        fields["search"] = fields["search"] or {}
        return cls(**fields)

    def as_dict(self) -> dict:
        return {"type": self.type, "tolerance": self.tolerance,
                "min_eigenvalue_ratio": self.min_eigenvalue_ratio,
                "min_point": list(self.min_point),
                "min_eigenvalue": self.min_eigenvalue, "max_eigenvalue": self.max_eigenvalue,
                "negative_area_fraction": self.negative_area_fraction,
                "degenerate_area_fraction": self.degenerate_area_fraction,
                "where": self.where, "warning": self.warning, "search": self.search}


def _box(where: dict) -> str:
    b = where.get("bbox")
    return "[]" if b is None else "[" + ", ".join(f"{v:.4g}" for v in b) + "]"


def _share(fraction: float) -> str:
    return (f"{100 * fraction:.3g}% of the domain" if fraction > 0 else
            "a set of no measurable area (below the sub-samples' resolution)")


def type_reason(ps: dict) -> str:
    """The sentence of TypeCertificate.reason from its report numbers (as_dict)."""
    x, y = ps.get("min_point") or (float("nan"), float("nan"))
    at = f"min λmin/λmax {ps['min_eigenvalue_ratio']:.3g} at (x, y) = ({x:.6g}, {y:.6g})"
    w = ps.get("where") or {}
    if ps["type"] == "mixed":
        return (f"type mixed: F has a negative eigenvalue on "
                f"{_share(ps['negative_area_fraction'])} (area {w.get('area', 0.0):.3g}, "
                f"within the box {_box(w)}; {at}): the principal symbol is indefinite there "
                "and the clamped problem is ill-posed")
    if ps["type"] == "degenerate":
        return (f"type degenerate: |λmin/λmax| ≤ {ps['tolerance']:.0e} on "
                f"{_share(ps['degenerate_area_fraction'])}, within the box {_box(w)} ({at}): "
                "parabolic there, and the clamped problem is ill-posed")
    return (f"type elliptic: F is definite on the whole domain ({at}, above the tolerance "
            f"{ps['tolerance']:.0e})")


def point_ratio(F: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """ρ = λmin/max(|λmin|, |λmax|) per point, 0 where F vanishes (max |λ| ≤ 1e-300 or
    below ``scale``, the absolute size under which F counts as zero), and λmin."""
    lmin, lmax = eigenvalues(F)
    size = np.maximum(np.abs(lmin), np.abs(lmax))
    zero = size <= max(scale, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(zero, 0.0, lmin / np.where(zero, 1.0, size)), lmin


def _codes(ratio: np.ndarray, tol: float) -> np.ndarray:
    """0 definite, 1 degenerate, 2 negative (docs/theory.md §6)."""
    return np.where(ratio < -tol, 2, np.where(np.abs(ratio) <= tol, 1, 0))


# -- the objective and its gradient -------------------------------------------------------

def _objectives(F: np.ndarray, G: np.ndarray | None, S: float):
    """ρ and λmin/S per point, with their gradients (N, 2) when ∂F is given (G[:, m] = ∂_m F).
    """
    a, b, c = F[:, 0, 0], F[:, 0, 1], F[:, 1, 1]
    mid, rad = 0.5 * (a + c), np.hypot(0.5 * (a - c), b)
    lmin, lmax = mid - rad, mid + rad
    ratio_is_pm1 = np.abs(lmin) > np.abs(lmax)          # |λmin| is the scale: ρ = ±1
    size = np.where(ratio_is_pm1, np.abs(lmin), np.abs(lmax))
    size = np.where(size > 0, size, 1.0)
    rho = lmin / size
    if G is None:
        return rho, lmin / S, None, None
    # eigenvectors from the angle of the major axis (robust at a = c, b = 0)
    th = 0.5 * np.arctan2(2 * b, a - c)
    u = np.stack([np.cos(th), np.sin(th)], 1)           # λmax
    v = np.stack([-np.sin(th), np.cos(th)], 1)          # λmin
    dlmin = np.einsum("ni,nmij,nj->nm", v, G, v)
    dlmax = np.einsum("ni,nmij,nj->nm", u, G, u)
    drho = (dlmin * lmax[:, None] - lmin[:, None] * dlmax) / (lmax ** 2 + 1e-300)[:, None]
    drho = np.where(ratio_is_pm1[:, None], 0.0, drho)
    return rho, lmin / S, drho, dlmin / S


class _Field:
    """The fabric as the minimiser sees it: values and gradients at many points per call."""

    def __init__(self, fabric: FabricField, domain: Domain, S: float, step: float):
        self.fabric, self.domain, self.S, self.step = fabric, domain, S, step
        self.calls = self.points = 0

    def at(self, pts: np.ndarray, inside: bool = True):
        """(ρ, λmin/S) and their gradients at pts; outside Ω (or where F is not finite)
        both are 2 with zero gradient, so a line search never steps out of Ω."""
        self.calls += 1
        self.points += len(pts)
        with np.errstate(all="ignore"):
            fs = self.fabric.evaluate(pts)
            G = fs.grad
            if G is None:   # central differences, one batched evaluation
                e = self.step * np.eye(2)
                shifted = np.concatenate([pts + e[0], pts - e[0], pts + e[1], pts - e[1]])
                Fs = self.fabric.evaluate(shifted).F.reshape(4, len(pts), 2, 2)
                G = np.stack([(Fs[0] - Fs[1]), (Fs[2] - Fs[3])], 1) / (2 * self.step)
            rho, lam, drho, dlam = _objectives(fs.F, G, self.S)
        ok = np.isfinite(rho) & np.isfinite(drho).all(1) & np.isfinite(dlam).all(1)
        if inside and not _is_box(self.domain):   # a box is its bounds: L-BFGS-B keeps to it
            ok &= self.domain.contains(pts)
        for arr, grad in ((rho, drho), (lam, dlam)):
            arr[~ok] = 2.0
            grad[~ok] = 0.0
        return rho, lam, drho, dlam, fs.F


def _is_box(domain: Domain) -> bool:
    return domain.shape == "rectangle" and len(domain.loops) == 1


def _grid_minima(values: np.ndarray, shape: tuple[int, int], inside: np.ndarray,
                 k: int) -> np.ndarray:
    """Indices (into the inside points) of up to k grid local minima, smallest first and at
    least 1/k of the grid apart (ties along a valley spread out along it)."""
    full = np.full(inside.size, np.inf)
    full[inside] = values
    V = full.reshape(shape)
    P = np.pad(V, 1, constant_values=np.inf)
    nx, ny = shape
    is_min = np.ones(shape, bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                is_min &= V <= P[1 + di:1 + di + nx, 1 + dj:1 + dj + ny]
    cand = np.flatnonzero(is_min.ravel() & inside)
    cand = cand[np.argsort(full[cand], kind="stable")]
    ij = np.stack(np.unravel_index(cand, shape), 1)
    sep = max(nx, ny) / k
    picks = []
    while len(cand) and len(picks) < k:
        picks.append(cand[0])
        far = np.abs(ij - ij[0]).max(1) > sep
        cand, ij = cand[far], ij[far]
    pos = np.cumsum(inside) - 1                       # full index -> inside index
    return pos[np.asarray(picks, int)]


def _minimise(fn, z0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Independent minimisations of a separable objective from the rows of z0, as one
    L-BFGS-B problem (one vectorised evaluation per iteration)."""
    from scipy.optimize import minimize

    shape = z0.shape

    def f(z):
        val, grad = fn(z.reshape(shape))
        return float(val.sum()), grad.ravel()

    res = minimize(f, z0.ravel(), jac=True, method="L-BFGS-B",
                   bounds=list(zip(np.broadcast_to(lo, shape).ravel(),
                                   np.broadcast_to(hi, shape).ravel(), strict=True)),
                   options={"maxiter": 200, "ftol": 1e-15, "gtol": 1e-14})
    return res.x.reshape(shape)


def _local_minima(fld: _Field, domain: Domain, pts: np.ndarray, shape, inside, rho, lam,
                  bpts, bpiece, bu, brho, blam) -> np.ndarray:
    """Points of the local minima of ρ and λmin/S, from the smallest samples inside Ω and
    along the boundary pieces."""
    x0, y0, x1, y1 = domain.bbox
    c, L = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)]), max(x1 - x0, y1 - y0)
    starts = [pts[_grid_minima(v, shape, inside, STARTS)] for v in (rho, lam)]
    n0 = len(starts[0])
    z0 = (np.concatenate(starts) - c) / L

    def interior(z):
        p = c + L * z
        r, lm, dr, dl, _ = fld.at(p)
        first = np.arange(len(z)) < n0
        return np.where(first, r, lm), L * np.where(first[:, None], dr, dl)

    lo = (np.array([x0, y0]) - c) / L
    hi = (np.array([x1, y1]) - c) / L
    found = [c + L * _minimise(interior, z0, lo, hi)]
    if not _is_box(domain) and len(bpts):
        pieces = domain.pieces
        picks = [np.argsort(v, kind="stable")[:BOUNDARY_STARTS] for v in (brho, blam)]
        nb0 = len(picks[0])
        idx = np.concatenate(picks)
        which, u0 = bpiece[idx], bu[idx]

        def along(u):
            u = u[:, 0]
            p = np.empty((len(u), 2))
            t = np.empty((len(u), 2))
            for k in np.unique(which):
                sel = which == k
                p[sel] = pieces[k].point(u[sel])
                t[sel] = pieces[k].tangent(u[sel]) * pieces[k].length
            r, lm, dr, dl, _ = fld.at(p, inside=False)
            first = np.arange(len(u)) < nb0
            g = np.where(first[:, None], dr, dl)
            return np.where(first, r, lm), (g * t).sum(1)[:, None]

        ub = _minimise(along, u0[:, None], np.zeros(1), np.ones(1))[:, 0]
        bp = np.empty((len(ub), 2))
        for k in np.unique(which):
            bp[which == k] = pieces[k].point(ub[which == k])
        found.append(bp)
    return np.concatenate(found)


#: certificates per fabric object, by (domain, tolerance, samples), so a backend asked to
#: solve the fabric the verdict certified uses the verdict's own certificate
_MEMO: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _domain_key(domain: Domain) -> tuple:
    return (domain.shape, repr(sorted(domain.params.items())), domain.holes)


def certify(fabric: FabricField, domain: Domain, *, tolerance: float = DEFINITE_TOLERANCE,
            samples: int = 80, sample: FabricSample | None = None,
            boundary: np.ndarray | None = None, boundary_sample: FabricSample | None = None
            ) -> tuple[TypeCertificate, dict[str, np.ndarray]]:
    """The type certificate of the fabric on the domain, and the per-sample ρ and type code
    on the verdict grid (for maps). ``sample`` / ``boundary_sample``: the fabric already
    evaluated at the grid (``verdict.sample_points``) and at ``boundary``."""
    from workbench.continuum.sampling import sample_grid

    xs, ys, inside_full = sample_grid(domain, samples)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], 1)[inside_full]
    fs = fabric.evaluate(pts) if sample is None else sample
    if boundary is None:
        u = np.linspace(0.0, 1.0, BOUNDARY_SAMPLES)
        boundary = np.concatenate([p.point(u) for p in domain.pieces])
        boundary_sample = None
    bs = fabric.evaluate(boundary) if boundary_sample is None else boundary_sample
    F_all = np.concatenate([fs.F, bs.F])
    lmin_all, lmax_all = eigenvalues(F_all)
    S = float(np.max(np.maximum(np.abs(lmin_all), np.abs(lmax_all)), initial=0.0))
    floor = tolerance * S
    ratio, lam = point_ratio(fs.F, floor)
    bratio, blam = point_ratio(bs.F, floor)
    constant = bool(np.all(F_all == F_all[:1])) and (
        fs.grad is None or not np.any(fs.grad)) and not np.any(fs.lap)
    search: dict = {"grid_samples": int(len(pts)), "boundary_samples": int(len(boundary))}
    cand_pts = [pts, boundary]
    cand_ratio = [ratio, bratio]
    cand_lmin = [lam, blam]
    if constant or S == 0:
        search["local_minimisation"] = "none: F is the same at every sample and does not vary"
    else:
        fld = _Field(fabric, domain, S, 1e-6 * domain.diameter)
        npb = len(boundary) // max(len(domain.pieces), 1)
        bpiece = np.repeat(np.arange(len(domain.pieces)), npb)[:len(boundary)]
        bu = np.tile(np.linspace(0.0, 1.0, npb), len(domain.pieces))[:len(boundary)]
        if len(bpiece) != len(boundary):   # a caller's own boundary points: no piece search
            bpiece = bu = np.zeros(0)
        minima = _local_minima(fld, domain, pts, (len(xs), len(ys)), inside_full, ratio, lam / S,
                               boundary if len(bpiece) else np.zeros((0, 2)), bpiece, bu,
                               bratio, blam / S)
        with np.errstate(all="ignore"):
            mF = fabric.evaluate(minima).F
        keep = np.isfinite(mF).all(axis=(1, 2))
        mratio, mlam = point_ratio(mF[keep], floor)
        cand_pts.append(minima[keep])
        cand_ratio.append(mratio)
        cand_lmin.append(mlam)
        search.update({"local_minimisation": "L-BFGS-B from the smallest samples of "
                       "λmin/λmax and λmin/max|λ| (inside and along the boundary)",
                       "starts": int(len(minima)), "evaluations": fld.calls,
                       "points_evaluated": fld.points})
    P = np.concatenate(cand_pts)
    R = np.concatenate(cand_ratio)
    LM = np.concatenate(cand_lmin)
    codes = _codes(R, tolerance)
    kind = "mixed" if (codes == 2).any() else "degenerate" if (codes == 1).any() else "elliptic"
    k = int(np.argmin(R))
    search["found_below_samples"] = bool(R.min() < min(ratio.min(initial=np.inf),
                                                         bratio.min(initial=np.inf)))
    grid_code = _codes(ratio, tolerance)
    n = len(pts)
    neg_frac = float((grid_code == 2).sum() / n)
    deg_frac = float((grid_code == 1).sum() / n)
    where = None
    if kind != "elliptic":
        full_code = np.zeros(inside_full.size, int)
        full_code[inside_full] = grid_code
        def classify(points):
            with np.errstate(all="ignore"):
                return _codes(point_ratio(fabric.evaluate(points).F, floor)[0], tolerance)

        neg_frac, deg_frac, spts, nsub, sub_area = measure_region(
            domain, xs, ys, inside_full, full_code, P[codes != 0], classify)
        bad = np.concatenate([P[codes != 0], spts])
        area_total = float(inside_full.sum() * (xs[1] - xs[0]) * (ys[1] - ys[0]))
        step = max(1, int(np.ceil(len(bad) / 50)))
        frac = neg_frac if kind == "mixed" else deg_frac
        where = {"kind": "negative eigenvalue" if kind == "mixed" else "zero eigenvalue",
                 "bbox": [float(bad[:, 0].min()), float(bad[:, 1].min()),
                          float(bad[:, 0].max()), float(bad[:, 1].max())],
                 "centroid": bad.mean(0).tolist(),
                 "area": frac * area_total, "area_fraction": frac,
                 "area_resolution": sub_area, "points": bad[::step].tolist(),
                 "sub_samples": int(nsub)}
    warning = None
    if kind == "elliptic" and R.min() < NEAR_DEGENERATE:
        warning = (f"nearly degenerate: min λmin/λmax = {R.min():.3g} at (x, y) = "
                   f"({P[k, 0]:.6g}, {P[k, 1]:.6g}); the equation is elliptic, but its "
                   f"solutions vary on scales √(λmin/λmax) = {np.sqrt(R.min()):.3g} times "
                   "the load's, which a solve must resolve")
    cert = TypeCertificate(kind, tolerance, float(R[k]), (float(P[k, 0]), float(P[k, 1])),
                           float(LM.min()), float(lmax_all.max(initial=0.0)), neg_frac,
                           deg_frac, where, warning, search)
    remember(fabric, domain, cert)
    return cert, {"min_eigenvalue_ratio": ratio, "type_code": grid_code}


def remember(fabric: FabricField, domain: Domain, cert: TypeCertificate | dict) -> None:
    """Make ``cert`` the certificate :func:`require_elliptic` uses for this fabric object on
    this domain (a verdict read back from the stage cache is remembered this way)."""
    if isinstance(cert, dict):
        cert = TypeCertificate.from_dict(cert)
    try:
        _MEMO.setdefault(fabric, {})[_domain_key(domain)] = cert
    except TypeError:   # a fabric that cannot be weakly referenced: nothing remembered
        pass


def certify_points(fabric: FabricField, points: np.ndarray,
                   tolerance: float = DEFINITE_TOLERANCE) -> TypeCertificate:
    """The type from F at given points only (no search, no area): for a domain whose
    boundary only a mesher knows, at the mesh's nodes."""
    with np.errstate(all="ignore"):
        F = fabric.evaluate(points).F
    lmin, lmax = eigenvalues(F)
    S = float(np.max(np.maximum(np.abs(lmin), np.abs(lmax)), initial=0.0))
    ratio, lam = point_ratio(F, tolerance * S)
    codes = _codes(ratio, tolerance)
    kind = "mixed" if (codes == 2).any() else "degenerate" if (codes == 1).any() else "elliptic"
    k = int(np.argmin(ratio))
    where = None
    if kind != "elliptic":
        bad = points[codes != 0]
        where = {"kind": "negative eigenvalue" if kind == "mixed" else "zero eigenvalue",
                 "bbox": [*map(float, bad.min(0)), *map(float, bad.max(0))],
                 "points": bad[::max(1, len(bad) // 50)].tolist()}
    return TypeCertificate(kind, tolerance, float(ratio[k]),
                           (float(points[k, 0]), float(points[k, 1])), float(lam.min()),
                           float(lmax.max()), float(np.mean(codes == 2)),
                           float(np.mean(codes == 1)), where, None,
                           {"local_minimisation": "none: the domain's boundary is known only "
                            "to the mesher; F checked at its nodes", "points": len(points)})


def require_elliptic(fabric: FabricField, domain: Domain, who: str,
                     points: np.ndarray | None = None) -> TypeCertificate:
    """The certificate a solve needs (the verdict's own when it certified this fabric on
    this domain, else a new one at the default tolerance; at ``points``, the mesh's nodes,
    when the domain has no boundary pieces); FabricError with the verdict's reason when the
    type is not elliptic."""
    try:
        cert = _MEMO.get(fabric, {}).get(_domain_key(domain))
    except TypeError:   # a fabric that cannot be weakly referenced
        cert = None
    if cert is None and not domain.pieces:
        if points is None:
            raise FabricError(f"{who}: the domain has no boundary pieces: the fabric's type "
                              "can be certified only at the mesh's nodes")
        cert = certify_points(fabric, points)
    elif cert is None:
        cert, _ = certify(fabric, domain)
    if not cert.accepts:
        raise FabricError(f"{who}: refused: {cert.reason()} (docs/theory.md §6)")
    return cert
