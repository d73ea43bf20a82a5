"""Fabric estimator ``loop``: the paper's loop fabric F from a packing (docs/theory.md §3).

Per loop ℓ, ``S^ℓ = Σ_{c∈ℓ} t^c_ℓ t^c_ℓ`` (t from the loop centre to its contact points);
the field is ``F(r) = Σ_ℓ W(r - r^ℓ) S^ℓ / Σ_ℓ W(r - r^ℓ) z^ℓ``, the smooth version of
``(1/(2 N_C(L))) Σ_{ℓ∈L} Σ_c t t`` (Σ_ℓ z^ℓ = 2 N_C in the bulk). ∇·F and ΔF come from the
kernel's analytic derivatives (workbench.grains.coarse_grain). The contact-normal fabric
``G = <n n>`` (docs/theory.md §3, §8) is available as ``normal_fabric(points)``.
"""

from __future__ import annotations

import hashlib
from typing import Literal

import numpy as np
from pydantic import Field

from workbench import Context, FabricEstimator, FabricField, FabricSample, Params, hookimpl
from workbench.continuum.fabric import spectral_norm, symmetric
from workbench.errors import FabricError
from workbench.grains.coarse_grain import (
    Kernel,
    SmoothField,
    correlation_length,
    grains_in_kernel,
    make_kernel,
    width_from_M,
)
from workbench.grains.network import ContactNetwork, build_network
from workbench.grains.packing import Packing

DEFAULT_M = 500.0
#: loops used to estimate ξ_f (a deterministic subsample beyond this)
XI_SITES = 20000


class GrainFabricParams(Params):
    #: M, the grains the kernel averages over (kernel width w from M = φ_n A_eff, A_eff =
    #: (∫K)²/∫K² the kernel's effective area: 4π w² Gaussian; docs/theory.md §3); default 500
    M: float | None = Field(None, gt=0)
    #: kernel width w (per-axis standard deviation) in length units, instead of M
    kernel_width: float | None = Field(None, gt=0)
    kernel: Literal["gaussian", "lucy"] = "gaussian"
    #: gap tolerance (fraction of the radius sum) for contacts from geometry
    tolerance: float = Field(1e-6, ge=0)
    #: listed contact entries without a force count when their gap is at most this fraction of
    #: the radius sum (entries with zero force never count; see workbench.grains.contact_filter)
    gap_tolerance: float = Field(1e-3, ge=0)
    #: rattler threshold: grains with fewer contacts are removed iteratively (docs/theory.md §2)
    min_contacts: int = Field(2, ge=0, le=1000)
    #: what to do with crossing branch vectors: drop the longer one of each pair, or refuse
    crossings: Literal["drop", "error"] = "drop"
    #: loop weights in the average: "contacts" (z^ℓ, the paper's F(r) = Σ Σ t t / 2N_C(L)) or
    #: "area" (A^ℓ, the area-weighted average of eq. `average`; A^ℓ = area of the polygon of
    #: the loop's grain centres)
    weighting: Literal["contacts", "area"] = "contacts"


def _tensor_comps(T: np.ndarray) -> np.ndarray:
    """(P, 2, 2) → (P, 3) components xx, xy, yy."""
    return np.stack([T[:, 0, 0], T[:, 0, 1], T[:, 1, 1]], 1)


def _outer_comps(v: np.ndarray) -> np.ndarray:
    """(P, 2) → (P, 3) components of v v."""
    return np.stack([v[:, 0] ** 2, v[:, 0] * v[:, 1], v[:, 1] ** 2], 1)


def principal_angle(F: np.ndarray) -> float:
    """Direction of the major principal axis of a symmetric 2×2 tensor, degrees in (-90, 90]."""
    return float(np.degrees(0.5 * np.arctan2(2 * F[0, 1], F[0, 0] - F[1, 1])))


def axis_angle_between(F1: np.ndarray, F2: np.ndarray) -> float:
    """Angle between the major principal axes of two tensors, degrees in [0, 90]."""
    d = abs(principal_angle(F1) - principal_angle(F2)) % 180.0
    return float(min(d, 180.0 - d))


def resolve_width(network: ContactNetwork, window: float | None,
                  width: float | None, kernel: str = "gaussian") -> tuple[float, float]:
    """(width, M) from either M or a kernel width; M = φ_n A_eff, A_eff = (∫K)²/∫K² the
    kernel's effective area (docs/theory.md §3)."""
    if window is not None and width is not None:
        raise FabricError("[fabric] give either M (grains per neighbourhood) or "
                          "kernel_width, not both")
    rho = network.number_density()
    if width is not None:
        if not width > 0:
            raise FabricError(f"[fabric] kernel_width must be > 0, got {width}")
        return float(width), grains_in_kernel(make_kernel(kernel, width), rho)
    M = DEFAULT_M if window is None else window
    if not M > 1:
        raise FabricError(f"[fabric] M must be > 1 grain, got {M}")
    return width_from_M(M, rho, kernel), float(M)


def network_for(packing: Packing, params: GrainFabricParams) -> ContactNetwork:
    if not isinstance(packing, Packing):
        raise FabricError(f"the fabric estimator needs a Packing, got {type(packing).__name__}")
    return build_network(packing, tolerance=params.tolerance, min_contacts=params.min_contacts,
                         crossings=params.crossings, gap_tolerance=params.gap_tolerance)


def frame_networks(packing: Packing, params: GrainFabricParams) -> list[ContactNetwork]:
    """One network per frame of a time series (``provenance["frames"]``, set by the dump
    importers' ``frames = [first, last]``), the last frame's last; else the packing's own."""
    frames = packing.provenance.get("frames") or (packing,)
    return [network_for(p, params) for p in frames]


def time_average(nets: list[ContactNetwork]) -> dict | None:
    """What the report says of a time average: how many frames and their timesteps."""
    if len(nets) < 2:
        return None
    return {"frames": len(nets),
            "timesteps": [n.packing.provenance.get("timestep") for n in nets],
            "rule": "sites of every frame pooled: F = Σ_t Σ W v / Σ_t Σ W ω (time average "
                    "of numerator and denominator, as MercuryCG averages fields)"}


class GrainFabricField(FabricField):
    """A coarse-grained tensor field from grain-scale data, F = c · T(f) where f is a
    SmoothField of the three components and T a fixed linear map of them (identity, or the
    ε-rotation ε·X·ε^T: (xx, xy, yy) → (yy, -xy, xx)). Also carries the normal fabric G."""

    def __init__(self, network: ContactNetwork, kernel: Kernel, M: float, field: SmoothField,
                 scale: float = 1.0, rotate: bool = False):
        self.network = network
        self.kernel = kernel
        self.M = M
        self.field = field
        self.scale = scale
        self.rotate = rotate
        self.coarse_graining_scale = kernel.width
        pk = self.packing_ = network.packing
        self._normals = SmoothField(network.contact_points, _outer_comps(network.normals),
                                    np.ones(network.N_C), kernel, box=pk.box,
                                    periodic=pk.periodic, tilt=pk.tilt)
        #: loop weights of the average ("contacts" or "area"), when the field is a loop fabric
        self.weighting: str | None = None
        self._net_summary = None
        self.time_average: dict | None = None
        self._xi = None
        self._lap_noise: dict[bytes, float] = {}   # by the points it was evaluated on

    def _map(self, c: np.ndarray) -> np.ndarray:
        """Apply scale and rotation to component arrays (..., 3, ...) along axis 1."""
        if self.rotate:
            c = np.stack([c[:, 2], -c[:, 1], c[:, 0]], 1)
        return self.scale * c

    def evaluate(self, points: np.ndarray) -> FabricSample:
        f, g, lap = self.field.evaluate(np.asarray(points, float))
        f, g, lap = self._map(f), self._map(g), self._map(lap)
        F = symmetric(f[:, 0], f[:, 1], f[:, 2])
        # (∇·F)_x = ∂x Fxx + ∂y Fxy, (∇·F)_y = ∂x Fxy + ∂y Fyy
        div = np.stack([g[:, 0, 0] + g[:, 1, 1], g[:, 1, 0] + g[:, 2, 1]], 1)
        grad = np.stack([symmetric(g[:, 0, m], g[:, 1, m], g[:, 2, m]) for m in range(2)], 1)
        return FabricSample(F, div, symmetric(lap[:, 0], lap[:, 1], lap[:, 2]), grad)

    def laplacian_noise(self, points: np.ndarray) -> float:
        """RMS over the points of the spectral norm of ΔF that the loops' (or contacts')
        own scatter about F produces: the noise floor below which ΔF means nothing."""
        pts = np.ascontiguousarray(points, dtype=float)
        key = hashlib.sha1(pts.tobytes()).digest()
        if key not in self._lap_noise:
            _, _, lap = self.field.fluctuations().evaluate(pts)
            lap = self._map(lap)
            norm = spectral_norm(symmetric(lap[:, 0], lap[:, 1], lap[:, 2]))
            self._lap_noise[key] = float(np.sqrt(np.mean(norm**2)))
        return self._lap_noise[key]

    def values(self, points: np.ndarray) -> np.ndarray:
        """F alone (N, 2, 2) at points: a quarter of the work of evaluate()."""
        f = self._map(self.field.value(np.asarray(points, float)))
        return symmetric(f[:, 0], f[:, 1], f[:, 2])

    def normal_fabric(self, points: np.ndarray) -> np.ndarray:
        """Coarse-grained contact-normal fabric G = <n n> (N, 2, 2), unit trace (docs/theory.md §3;
        used by the Coulomb check of §8)."""
        f = self._normals.value(np.asarray(points, float))
        return symmetric(f[:, 0], f[:, 1], f[:, 2])

    def network_summary(self) -> dict:
        if self._net_summary is None:
            self._net_summary = self.network.summary()
        return self._net_summary

    def xi_f(self) -> dict:
        """Fabric correlation length from the loops (docs/theory.md §3): decay length of the
        autocorrelation of δF^ℓ = F^ℓ - F(r^ℓ), the loop fabric's deviation from the
        coarse-grained loop fabric at its centre (so imposed smooth modulations do not count
        as correlated disorder). Length units of the packing."""
        if self._xi is None:
            net = self.network
            if net.N_L < 3:
                self._xi = {"xi_f": 0.0, "decayed": False, "r": [], "C": []}
                return self._xi
            loop = loop_field(net, self.kernel, self.M, self.weighting or "contacts")
            pick = np.arange(net.N_L)
            if net.N_L > XI_SITES:     # bound the cost: a deterministic subsample of loops
                pick = np.sort(np.random.default_rng(0).choice(net.N_L, XI_SITES,
                                                               replace=False))
            x = net.loop_centers[pick]
            Fl = _tensor_comps(net.loop_fabric[pick])
            Fcg = loop.field.value(x)
            d = (Fl - Fcg) * np.array([1.0, np.sqrt(2.0), 1.0])
            spacing = np.sqrt(net.region_area() / net.N_L)
            self._xi = correlation_length(x, d, r_max=8 * spacing, box=net.packing.box,
                                          periodic=net.packing.periodic,
                                          tilt=net.packing.tilt,
                                          max_sites=XI_SITES)
            self._xi["loop_spacing"] = float(spacing)
        return self._xi

    def summary(self, points: np.ndarray) -> dict:
        pts = np.asarray(points, float)
        F = self.values(pts)
        mean = F.mean(axis=0)
        lo, hi = np.linalg.eigvalsh(mean)
        comps = _tensor_comps(F)
        tr = float(np.trace(mean))
        xi = self.xi_f()
        diameter, unit = self.network.grain_diameter()
        return {
            "mean": [float(mean[0, 0]), float(mean[0, 1]), float(mean[1, 1])],
            "coarse_graining_scale": float(self.coarse_graining_scale),
            "kernel": self.kernel.name, "width": float(self.kernel.width),
            "weighting": self.weighting,
            "M": float(self.M),
            "kernel_effective_area": float(self.kernel.effective_area),
            "xi_f": float(xi["xi_f"]),
            "grain_diameter": diameter,
            "length_unit": unit,
            "xi_f_detail": {"decayed_within_r_max": xi.get("decayed", False),
                            "loop_spacing": xi.get("loop_spacing"),
                            "unit": "packing length units",
                            "r": [round(v, 4) for v in xi["r"][:16]],
                            "C": [round(v, 4) for v in xi["C"][:16]]},
            "anisotropy": {"eigenvalue_ratio": float(hi / lo) if lo > 0 else float("inf"),
                           "major_axis_deg": principal_angle(mean)},
            "fluctuation": {"std": comps.std(axis=0).tolist(),
                            "relative": float(np.sqrt((comps.var(axis=0)).sum()) / tr)
                            if tr else None},
            "network": self.network_summary(),
            **({"time_average": self.time_average} if self.time_average else {}),
        }


def loop_field(network: ContactNetwork, kernel: Kernel, M: float,
               weighting: str = "contacts",
               frames: list[ContactNetwork] | None = None) -> GrainFabricField:
    """The loop fabric field (docs/theory.md §3) of a network with a given kernel.

    weighting "contacts": F = Σ W S^ℓ / Σ W z^ℓ (S^ℓ = z^ℓ F^ℓ), the paper's
    (1/2N_C(L)) Σ_ℓ Σ_c t t; "area": F = Σ W A^ℓ F^ℓ / Σ W A^ℓ (eq. `average`). With
    ``frames`` (networks of several frames of one box), the loops of every frame are pooled,
    so numerator and denominator are time averages.
    """
    nets = frames if frames else [network]
    if any(n.N_L == 0 for n in nets):
        raise FabricError("the contact network has no loops (no bounded faces), so the loop "
                          "fabric is undefined; use the contact estimator")
    if weighting not in ("contacts", "area"):
        raise FabricError(f"weighting must be 'contacts' or 'area', got {weighting!r}")
    pk = network.packing
    vals, wts = [], []
    for n in nets:
        if weighting == "contacts":
            vals.append(_tensor_comps(n.loop_sum))
            wts.append(n.loop_z.astype(float))
        else:
            wts.append(n.loop_area)
            vals.append(_tensor_comps(n.loop_fabric) * n.loop_area[:, None])
    f = SmoothField(np.concatenate([n.loop_centers for n in nets]), np.concatenate(vals),
                    np.concatenate(wts), kernel, box=pk.box, periodic=pk.periodic,
                    tilt=pk.tilt)
    out = GrainFabricField(network, kernel, M, f)
    out.weighting = weighting
    out.time_average = time_average(nets)
    return out


class GrainFabricEstimator(FabricEstimator):
    """What the grain-scale estimators share: they read the packing, and their averaging size
    M can be chosen (the AveragingEstimator capability)."""

    needs_packing = True

    def params_for_M(self, params: GrainFabricParams, M: float) -> GrainFabricParams:
        """The same parameters with M grains per neighbourhood (an M sweep)."""
        return params.model_copy(update={"M": float(M), "kernel_width": None})


class LoopEstimator(GrainFabricEstimator):
    name = "loop"
    description = "loop fabric F of the paper from the packing's contact loops, coarse-grained"
    Params = GrainFabricParams

    def estimate(self, params: GrainFabricParams, context: Context) -> GrainFabricField:
        nets = frame_networks(context.packing, params)
        w, M = resolve_width(nets[-1], params.M, params.kernel_width, params.kernel)
        return loop_field(nets[-1], make_kernel(params.kernel, w), M, params.weighting, nets)


@hookimpl
def stressgeo_fabric_estimators():
    return [LoopEstimator]
