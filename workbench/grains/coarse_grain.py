"""Coarse-graining of per-loop and per-contact quantities into smooth fields (docs/theory.md §3).

A field is the kernel-weighted ratio

    f(r) = Σ_s W(r - x_s) v_s / Σ_s W(r - x_s) ω_s

of values v_s and weights ω_s carried by sites x_s (loop centres, contact points). With
``v_s = Σ_{c∈ℓ} t t`` and ``ω_s = z^ℓ`` this is the loop fabric of docs/theory.md §3,
``F(r) = (1/(2 N_C(L))) Σ_{ℓ∈L} Σ_c t t`` with a smooth neighbourhood L (in the bulk every
contact borders two loops, so Σ_ℓ z^ℓ = 2 N_C). Because W is smooth and known in closed form,
the gradient and Laplacian of f follow exactly from the quotient rule with the analytic
kernel derivatives; no finite differences.

Kernels are normalised (∫W d²r = 1) and isotropic; ``width`` w is the same for all of them:
the per-axis standard deviation, ∫ x² W d²r = w². M, the number of grains a kernel really
averages over, is ``M = φ_n A_eff`` with φ_n the number density of force-bearing grains and
``A_eff = (∫W)² / ∫W²`` the kernel's effective area (theory.md §3): 4π w² for a Gaussian,
(1176π/275) w² ≈ 13.4 w² for Lucy's kernel.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import FabricError
from workbench.geometry.periodic import NeighbourSearch, PeriodicBox, minimum_image

__all__ = ["Kernel", "GaussianKernel", "LucyKernel", "make_kernel", "width_from_M",
           "grains_in_kernel",
           "SmoothField", "quotient", "correlation_length"]


class Kernel:
    """An isotropic, normalised 2D smoothing kernel with analytic derivatives."""

    name: str = ""
    width: float
    support: float

    def radial(self, r2: np.ndarray, derivatives: bool = True):
        """W, γ and ΔW as functions of the squared separation r² (any shape), with
        ∇W = γ d for d = r - x_s (the kernel is isotropic); zero outside the support.
        Without ``derivatives``, γ and ΔW are None."""
        raise NotImplementedError

    def terms(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """W, ∇W (w.r.t. the evaluation point) and ΔW at separations d = r - x_s (K, 2)."""
        W, g, L = self.radial(d[:, 0] ** 2 + d[:, 1] ** 2)
        return W, d * g[:, None], L

    @staticmethod
    def area_factor() -> float:
        """A_eff / w² of this kernel shape: A_eff = (∫W)² / ∫W² (theory.md §3)."""
        raise NotImplementedError

    @property
    def effective_area(self) -> float:
        """(∫W)² / ∫W², the area whose grains the kernel really averages over."""
        return self.area_factor() * self.width ** 2


class GaussianKernel(Kernel):
    """W = exp(-r²/2w²) / (2π w²), truncated at ``cutoff`` widths (the truncation leaves a
    relative error below exp(-cutoff²/2): 4e-6 at the default 5)."""

    name = "gaussian"

    def __init__(self, width: float, cutoff: float = 5.0):
        self.width = float(width)
        self.cutoff = float(cutoff)
        self.support = cutoff * self.width

    def area_factor(self) -> float:
        # truncated at c widths: ∫W = 1 - e^{-c²/2}, ∫W² = (1 - e^{-c²}) / (4π w²)
        c2 = self.cutoff ** 2
        return float(4 * np.pi * (1 - np.exp(-0.5 * c2)) ** 2 / (1 - np.exp(-c2)))

    def radial(self, r2, derivatives=True):
        w2 = self.width ** 2
        W = np.exp(r2 * (-0.5 / w2)) * (1.0 / (2 * np.pi * w2))
        W *= r2 <= self.support ** 2
        if not derivatives:
            return W, None, None
        return W, W * (-1.0 / w2), (r2 * (1.0 / w2 ** 2) - 2.0 / w2) * W


class LucyKernel(Kernel):
    """Lucy's compact kernel W = (5/πh²)(1 + 3q)(1 - q)³, q = r/h < 1; C² at the edge of its
    support h. Its per-axis second moment is 5h²/56, so h = √(56/5) w."""

    name = "lucy"

    def __init__(self, width: float):
        self.width = float(width)
        self.support = np.sqrt(56.0 / 5.0) * self.width

    @staticmethod
    def area_factor() -> float:
        # ∫W² = (50/πh²) ∫₀¹ (1+3q)²(1-q)⁶ q dq = (50/πh²)(11/210), h² = 56 w²/5
        return 1176.0 * np.pi / 275.0

    def radial(self, r2, derivatives=True):
        h = self.support
        C = 5.0 / (np.pi * h * h)
        q = np.minimum(np.sqrt(r2) / h, 1.0)
        om = 1.0 - q
        W = C * (1 + 3 * q) * om ** 3
        if not derivatives:
            return W, None, None
        g = -12.0 * C / h ** 2 * om ** 2                  # W'(r)/r, regular at r = 0
        L = -24.0 * C / h ** 2 * om * (1 - 2 * q)         # W'' + W'/r
        return W, g, L


def make_kernel(name: str, width: float) -> Kernel:
    """The kernel ``name`` ('gaussian' or 'lucy') of the given width."""
    if not (np.isfinite(width) and width > 0):
        raise FabricError(f"kernel width must be a positive number, got {width}")
    if name == "gaussian":
        return GaussianKernel(width)
    if name == "lucy":
        return LucyKernel(width)
    raise FabricError(f"unknown kernel {name!r}; expected 'gaussian' or 'lucy'")


def width_from_M(M: float, number_density: float, kernel: str = "gaussian") -> float:
    """Kernel width w with M = φ_n A_eff(w) grains per neighbourhood (docs/theory.md §3)."""
    if not M > 0:
        raise FabricError(f"window M (grains per neighbourhood) must be > 0, got {M}")
    if not number_density > 0:
        raise FabricError("cannot set the kernel width from M: number density is not positive")
    return float(np.sqrt(M / (number_density * make_kernel(kernel, 1.0).area_factor())))


def grains_in_kernel(kernel: Kernel, number_density: float) -> float:
    """M = φ_n A_eff: the number of grains the kernel averages over (theory.md §3)."""
    return float(number_density * kernel.effective_area)


def quotient(A, gA, lA, B, gB, lB):
    """f = A/B with its gradient and Laplacian from those of A (N, k) and B (N,).

    ∇f = ∇A/B - A∇B/B²,  Δf = ΔA/B - 2∇A·∇B/B² - AΔB/B² + 2A|∇B|²/B³.
    """
    Bi = 1.0 / B
    f = A * Bi[:, None]
    g = gA * Bi[:, None, None] - f[:, :, None] * (gB * Bi[:, None])[:, None, :]
    gAgB = np.einsum("nkd,nd->nk", gA, gB)
    gB2 = np.einsum("nd,nd->n", gB, gB)
    lap = (lA * Bi[:, None] - 2 * gAgB * (Bi ** 2)[:, None] - f * (lB * Bi)[:, None]
           + 2 * f * (gB2 * Bi ** 2)[:, None])
    return f, g, lap


class SmoothField:
    """f(r) = Σ_s W v_s / Σ_s W ω_s, evaluable with gradient and Laplacian at any points.

    sites (P, 2), values (P, k), weights (P,). On a periodic box (``box`` and ``periodic``
    given, ``tilt`` for a sheared cell) separations are minimum images, so the field is
    periodic.
    """

    def __init__(self, sites: np.ndarray, values: np.ndarray, weights: np.ndarray,
                 kernel: Kernel, box=None, periodic=(False, False), block_size: int = 32768,
                 tilt: float = 0.0):
        sites = np.asarray(sites, float)
        values = np.asarray(values, float)
        if values.ndim == 1:
            values = values[:, None]
        if len(sites) == 0:
            raise FabricError("nothing to coarse-grain: no sites (no loops or contacts)")
        if len(values) != len(sites) or len(weights) != len(sites):
            raise FabricError("coarse-graining: sites, values and weights differ in length")
        self.sites, self.values = sites, values
        self.weights = np.asarray(weights, float)
        self.kernel = kernel
        self.block_size = block_size
        self._box = PeriodicBox.from_box(box, periodic, tilt)
        if self._box is not None and 2 * kernel.support > self._box.min_length:
            raise FabricError(f"kernel support {kernel.support:.4g} is too wide for the "
                              f"periodic box {self._box.lengths.tolist()} (needs 2·support ≤ "
                              "box side)")
        self._search_tree: NeighbourSearch | None = None

    @property
    def _search(self) -> NeighbourSearch:
        # built on first evaluation, not pickled: a field read back from the stage cache
        # costs no KD-tree (nor the scipy.spatial import) until it is evaluated
        if self._search_tree is None:
            self._search_tree = NeighbourSearch(self.sites, self._box, self.kernel.support)
        return self._search_tree

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_search_tree": None}

    def _separation(self, p: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """p - s (points (r, 2) against sites (c, 2)) as (r, c) components, minimum images on
        a periodic box."""
        dx = p[:, 0, None] - s[None, :, 0]
        dy = p[:, 1, None] - s[None, :, 1]
        return (dx, dy) if self._box is None else self._box.image(dx, dy)

    def _blocks(self, pts: np.ndarray):
        """(rows, sites) blocks that cover every (point, site) pair within the support.

        The points are grouped by square tiles; one KD-tree query per tile finds the sites
        within the support of any point in it, and a tile's points are split into rows so
        that each dense block of pair terms stays small (a few hundred kB, cache-sized)."""
        R = self.kernel.support
        n = len(pts)
        span = np.maximum(np.ptp(pts, axis=0), 0.25 * R)
        tile = float(np.clip(np.sqrt(64.0 * np.prod(span) / n), 0.25 * R, R))
        cell = np.floor((pts - pts.min(0)) / tile).astype(np.int64)
        key = cell[:, 0] * (int(cell[:, 1].max()) + 1) + cell[:, 1]
        order = np.argsort(key, kind="stable")
        ks = key[order]
        first = np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]]))
        bounds = np.append(first, n)
        centres = pts.min(0) + (cell[order[first]] + 0.5) * tile
        reach = R + tile * (0.5 * np.sqrt(2.0)) * (1 + 1e-9) + 1e-12 * R
        near = self._search.ball(centres, reach)
        for t, cand in enumerate(near):
            if not cand:
                continue
            cand = np.asarray(cand, np.int64)
            rows = order[bounds[t]:bounds[t + 1]]
            step = max(1, self.block_size // len(cand))
            for a in range(0, len(rows), step):
                yield rows[a:a + step], cand

    def sums(self, points: np.ndarray, derivatives: bool = True):
        """Kernel sums at points: numerator (N, k), its gradient (N, k, 2) and Laplacian
        (N, k); denominator (N,), gradient (N, 2), Laplacian (N,). Without ``derivatives``
        the gradient and Laplacian sums are skipped (left zero), four times less work.

        Each block of pairs is dense: the kernel's radial terms for all its (point, site)
        pairs, then one matrix product with the sites' weights and values."""
        pts = np.asarray(points, float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise FabricError(f"evaluation points must be (N, 2), got {pts.shape}")
        n, k = len(pts), self.values.shape[1]
        wv = np.column_stack([self.weights, self.values])      # (P, 1 + k)
        S = np.zeros((n, 1 + k))
        G = np.zeros((n, 2, 1 + k))
        L = np.zeros((n, 1 + k))
        if n:
            for rows, cand in self._blocks(pts):
                p, s = pts[rows], self.sites[cand]
                dx, dy = self._separation(p, s)
                W, g, lap = self.kernel.radial(dx * dx + dy * dy, derivatives)
                v = wv[cand]
                S[rows] = W @ v
                if derivatives:
                    G[rows, 0] = (g * dx) @ v
                    G[rows, 1] = (g * dy) @ v
                    L[rows] = lap @ v
        gS = G.transpose(0, 2, 1)                               # (N, 1 + k, 2)
        return (S[:, 1:], np.ascontiguousarray(gS[:, 1:]), L[:, 1:], S[:, 0],
                np.ascontiguousarray(gS[:, 0]), L[:, 0])

    def _check(self, points, B):
        empty = ~(B > 0)
        if empty.any():
            p = np.asarray(points)[np.argmax(empty)]
            raise FabricError(
                f"{int(empty.sum())} of {len(B)} evaluation points have no data within the "
                f"kernel support {self.kernel.support:.4g} (e.g. ({p[0]:.4g}, {p[1]:.4g})); "
                "keep the domain inside the packing")

    def evaluate(self, points: np.ndarray):
        """f, ∇f (N, k, 2) and Δf (N, k) at points (N, 2)."""
        A, gA, lA, B, gB, lB = self.sums(points)
        self._check(points, B)
        return quotient(A, gA, lA, B, gB, lB)

    def fluctuations(self) -> SmoothField:
        """The field of the sites' deviations from the smooth field, v_s - ω_s f(r_s): the
        same kernel applied to pure noise, whose derivatives measure how much of ∇f and Δf
        the finite number of sites alone would produce."""
        dev = self.values - self.weights[:, None] * self.value(self.sites)
        out = SmoothField.__new__(SmoothField)
        out.__dict__.update(self.__dict__)
        out.values = dev
        return out

    def value(self, points: np.ndarray) -> np.ndarray:
        """f alone (N, k) at points (N, 2)."""
        A, _, _, B, _, _ = self.sums(points, derivatives=False)
        self._check(points, B)
        return A / B[:, None]


def correlation_length(sites: np.ndarray, fluct: np.ndarray, *, r_max: float, nbins: int = 32,
                       box=None, periodic=(False, False), max_sites: int = 20000,
                       seed: int = 0, min_pairs: int = 100, tilt: float = 0.0) -> dict:
    """Decay length of the spatial autocorrelation of fluctuations (docs/theory.md §3, ξ_f).

    fluct (P, k) are per-site fluctuation vectors (e.g. the components of F^ℓ - F(r^ℓ),
    weighted so that their dot product is the Frobenius product). The normalised correlation
    C(r) = <δ(s)·δ(s')>_{|s - s'| ≈ r} / <δ·δ> is binned up to r_max; ξ_f is where C first
    falls below 1/e (linear interpolation, C(0) = 1). Sites are subsampled to ``max_sites``
    (deterministically) to bound the pair count; the fluctuations' own mean is removed, and
    bins with fewer than ``min_pairs`` pairs are ignored as noise. Returns xi_f, the bin
    centres r and C(r).
    """
    x = np.asarray(sites, float)
    d = np.asarray(fluct, float)
    if len(x) > max_sites:
        pick = np.random.default_rng(seed).choice(len(x), max_sites, replace=False)
        x, d = x[pick], d[pick]
    d = d - d.mean(axis=0)
    var = float(np.einsum("pk,pk->", d, d) / len(d))
    if len(x) < 2 or var <= 0:
        return {"xi_f": 0.0, "r": [], "C": []}
    pbox = PeriodicBox.from_box(box, periodic, tilt)
    if pbox is not None:
        r_max = min(r_max, 0.5 * pbox.min_length)
    pairs = NeighbourSearch(x, pbox, r_max).pairs(r_max)
    diff = minimum_image(x[pairs[:, 1]] - x[pairs[:, 0]], pbox)
    r = np.hypot(diff[:, 0], diff[:, 1])
    prod = np.einsum("pk,pk->p", d[pairs[:, 0]], d[pairs[:, 1]])
    edges = np.linspace(0.0, r_max, nbins + 1)
    k = np.minimum(np.searchsorted(edges, r, side="right") - 1, nbins - 1)
    cnt = np.bincount(k, minlength=nbins)
    s = np.bincount(k, weights=prod, minlength=nbins)
    have = cnt >= min_pairs           # sparsely populated bins (below the spacing) are noise
    rc = 0.5 * (edges[1:] + edges[:-1])[have]
    C = s[have] / cnt[have] / var
    rr = np.concatenate([[0.0], rc])
    CC = np.concatenate([[1.0], C])
    below = np.nonzero(CC < np.exp(-1.0))[0]
    if len(below) == 0:
        xi = float(r_max)          # no decay within r_max: a lower bound
    else:
        b = below[0]
        c0, c1 = CC[b - 1], CC[b]
        xi = float(rr[b - 1] + (c0 - np.exp(-1.0)) / (c0 - c1) * (rr[b] - rr[b - 1]))
    return {"xi_f": xi, "decayed": bool(len(below)), "r": rc.tolist(), "C": C.tolist()}
