"""The Saint-Venant decay test (docs/theory.md §6, behaviour) and its exact homogeneous value.

Load: a self-equilibrated periodic pressure p(a) = P cos(q (a - a_mid)), q = 2π/λ, over one
whole side of a rectangular layer (λ = side length / periods, so its force and moment vanish);
the other sides are free. In an elliptic medium the stress it causes decays into the body over
a length of order λ; in a hyperbolic one it travels along characteristics without decay.

Measure: at depths z the amplitude A(z) of the λ-harmonic of σ along the side (over the
central whole periods), A² = |σ̂_aa|² + |σ̂_zz|² + 2|σ̂_az|² in the side's frame (a along, z
into the body); the decay length ℓ = -1/slope of a least-squares line through ln A(z).

Exact value for homogeneous F (the mean fabric), with the same side conditions as the
solve: the layer of the solve's thickness, loaded on top, free at the bottom (exact.py,
layer_harmonic; its side edges are periodic, the measurement skips the end periods where
free side edges differ). ψ = Re[e^{iqa} Φ(z)], Φ a sum of the four roots μ of the symbol
(q² + μ²)(F_aa q² + 2F_az q μ + F_zz μ²) = 0. The half-plane's value is reported beside it:
asymptotically A ∝ exp(-|q| z min(1, √det F / F_zz)), the decay length λ / (2π min(1,
√det F / F_zz)); a fabric soft along the side (F_aa ≪ F_zz) barely decays in a half-plane,
and the free bottom of a finite layer then sets the decay (diag(1e-8, 1), λ = 1, thickness
3: ℓ/λ = 2.459 in the layer, 1716 in the half-plane). The reported exact ℓ applies the same
line fit to the exact A(z) at the same depths.

A wavelength the solve or the coarse-graining cannot represent is refused (unresolvable).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.continuum import exact
from workbench.continuum.boundary_data import TractionBoundaryData
from workbench.continuum.probe import SIDES
from workbench.geometry.domain import Domain, Piece

#: amplitudes below this fraction of the shallowest one are numerical floor, not decay
FLOOR = 1e-4
#: decay lengths beyond this many times the homogeneous value read as "no decay"
PERSISTS = 3.0


@dataclass(frozen=True)
class DecayGeometry:
    side: str
    along: int
    depth_axis: int
    inward: int
    a0: float
    a1: float
    surface: float
    thickness: float
    periods: int
    pressure: float

    @property
    def wavelength(self) -> float:
        return (self.a1 - self.a0) / self.periods

    @property
    def mid(self) -> float:
        return 0.5 * (self.a0 + self.a1)

    def point(self, a: np.ndarray, z: np.ndarray) -> np.ndarray:
        pts = np.empty((np.size(a), 2))
        pts[:, self.along] = a
        pts[:, self.depth_axis] = self.surface + self.inward * z
        return pts

    def local_fabric(self, F: np.ndarray) -> tuple[float, float, float]:
        """(F_aa, F_az, F_zz) of a 2×2 F in the side's frame."""
        return exact.local_fabric(F, self.along, self.depth_axis, self.inward)


def geometry(domain: Domain, side: str, periods: int, pressure: float = 1.0) -> DecayGeometry:
    along, depth_axis, inward, _ = SIDES[side]
    x0, y0, x1, y1 = domain.params["bounds"]
    lo, hi = (x0, y0), (x1, y1)
    surface = hi[depth_axis] if inward < 0 else lo[depth_axis]
    return DecayGeometry(side, along, depth_axis, inward, lo[along], hi[along], surface,
                         hi[depth_axis] - lo[depth_axis], int(periods), float(pressure))


class PeriodicPressure:
    """p(a) = P cos(2π (a - a_mid)/λ) on the loaded side, pushing into the layer."""

    def __init__(self, g: DecayGeometry):
        self.g = g

    def __call__(self, points, piece: Piece, u):
        g = self.g
        p = g.pressure * np.cos(2 * np.pi * (points[:, g.along] - g.mid) / g.wavelength)
        return p[:, None] * piece.normal(u)


def tractions(g: DecayGeometry) -> dict:
    return {g.side: PeriodicPressure(g)}


def boundary_data(domain: Domain, g: DecayGeometry) -> TractionBoundaryData:
    return TractionBoundaryData(domain, tractions(g))


def default_depths(g: DecayGeometry, min_depth: float = 0.0) -> np.ndarray:
    """12 depths from max(0.1 λ, min_depth) to min(λ, half the thickness)."""
    lam = g.wavelength
    lo, hi = max(0.1 * lam, min_depth), min(1.0 * lam, 0.5 * g.thickness)
    return np.linspace(lo, max(hi, 1.5 * lo), 12)


def roots(F_local: tuple[float, float, float], q: float) -> tuple[complex, complex]:
    """The decaying roots μ_L (Laplacian factor) and μ_F (fabric factor), Im μ > 0."""
    _, mF = exact.slopes(F_local)
    return 1j * abs(q), abs(q) * complex(np.sign(q) * mF.real, mF.imag)


def exact_stress(F_local, wavelength: float, z: np.ndarray, pressure: float = 1.0,
                 thickness: float | None = None):
    """Complex amplitudes (σ_aa, σ_zz, σ_az) of the e^{iqa} harmonic at depths z in the
    homogeneous half-plane (thickness None) or the layer free at its bottom."""
    q = 2 * np.pi / wavelength
    amp = exact.layer_harmonic(F_local, q, np.asarray(z, float), thickness, top=pressure)
    return tuple(amp[:, 0, :])


def amplitude_of(s_aa, s_zz, s_az) -> np.ndarray:
    return np.sqrt(np.abs(s_aa) ** 2 + np.abs(s_zz) ** 2 + 2 * np.abs(s_az) ** 2)


def asymptotic_decay_length(F_local, wavelength: float) -> float:
    Faa, Faz, Fzz = F_local
    rate = min(1.0, np.sqrt(Faa * Fzz - Faz ** 2) / Fzz)
    return wavelength / (2 * np.pi * rate)


def decay_length(z: np.ndarray, A: np.ndarray) -> tuple[float | None, np.ndarray]:
    """ℓ from a line through ln A over the depths above the floor; inf if A does not fall."""
    keep = np.isfinite(A) & (A > FLOOR * A[0])
    if keep.sum() < 3:
        return None, keep
    slope = np.polyfit(z[keep], np.log(A[keep]), 1)[0]
    return (float(-1.0 / slope) if slope < 0 else float("inf")), keep


def measure(stress_at, g: DecayGeometry, depths,
            per_period: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """A(z) of a stress field (callable points -> (N, 3) xx, yy, xy) over the central whole
    periods (all but one at each end when there are at least four), and R(z), the same norm
    of the whole variation along the line (√2 × RMS of σ - its line mean; R = A when the
    response is the one harmonic)."""
    lam = g.wavelength
    skip = 1 if g.periods >= 4 else 0
    n = (g.periods - 2 * skip) * per_period
    a = g.a0 + skip * lam + (np.arange(n) + 0.5) * lam / per_period
    z = np.asarray(depths, float)
    pts = np.concatenate([g.point(a, np.full(n, zk)) for zk in z])
    s = stress_at(pts).reshape(len(z), n, 3)
    phase = np.exp(-2j * np.pi * (a - g.mid) / lam)
    hat = 2 * np.einsum("zni,n->zi", s, phase) / n            # xx, yy, xy harmonics
    comp = {0: hat[:, 0], 1: hat[:, 1]}
    s_aa, s_zz, s_az = comp[g.along], comp[g.depth_axis], hat[:, 2]
    dev = s - s.mean(axis=1, keepdims=True)
    R = np.sqrt(2 * np.mean(dev[..., 0] ** 2 + dev[..., 1] ** 2 + 2 * dev[..., 2] ** 2, axis=1))
    return amplitude_of(s_aa, s_zz, s_az), R


def _over(v: float | None, lam: float) -> float | None:
    """v/λ for the report (None for unmeasured; a non-decaying ℓ = inf is reported as None
    with decays = false)."""
    return None if v is None or not np.isfinite(v) else float(v / lam)


#: a wavelength needs at least this many mesh sizes (h, or h/p) to be represented
MESH_PER_WAVELENGTH = 4.0
#: ... and at least this many coarse-graining kernel widths to survive the averaging
#: (a Gaussian exp(-r²/2w²) keeps e^{-(2π w/λ)²/2} of it: 0.14 at λ = π w)
KERNEL_PER_WAVELENGTH = np.pi


def unresolvable(g: DecayGeometry, mesh_size: float | None = None,
                 kernel_width: float | None = None) -> str | None:
    """Why the wavelength cannot be measured (a mesh or a kernel wider than it allows), or
    None."""
    lam = g.wavelength
    if mesh_size is not None and lam < MESH_PER_WAVELENGTH * mesh_size:
        return (f"periods = {g.periods} make the wavelength {lam:.4g}, below "
                f"{MESH_PER_WAVELENGTH:g} mesh sizes ({mesh_size:.4g} each, h or h/order): the "
                f"solve cannot represent it; use periods ≤ "
                f"{int((g.a1 - g.a0) / (MESH_PER_WAVELENGTH * mesh_size))} or a finer mesh")
    if kernel_width is not None and lam < KERNEL_PER_WAVELENGTH * kernel_width:
        return (f"periods = {g.periods} make the wavelength {lam:.4g}, below π kernel widths "
                f"({kernel_width:.4g} each): coarse-graining averages it away; use periods ≤ "
                f"{int((g.a1 - g.a0) / (KERNEL_PER_WAVELENGTH * kernel_width))}")
    return None


def analyse(stress_at, g: DecayGeometry, mean_F: np.ndarray, depths=None,
            min_depth: float = 0.0, reference=None) -> dict:
    """Measured decay length over λ against the exact value of the homogeneous mean fabric's
    layer (of the harmonic A, which decides, and of the whole variation R); ``reference``: a
    stress field to compare with instead (a finer solve), the exact values reported beside."""
    z = default_depths(g, min_depth) if depths is None else np.asarray(depths, float)
    A, R = measure(stress_at, g, z)
    lam = g.wavelength
    FL = g.local_fabric(mean_F)
    A_exact = amplitude_of(*exact_stress(FL, lam, z, g.pressure, g.thickness))
    A_half = amplitude_of(*exact_stress(FL, lam, z, g.pressure))
    A_ref = measure(reference, g, z)[0] if reference is not None else A_exact
    ell, keep = decay_length(z, A)
    ell_total, _ = decay_length(z, R)

    def fitted(v):
        return decay_length(z[keep], v[keep])[0] if keep.sum() >= 3 else None

    ell_exact, ell_ref, ell_half = fitted(A_exact), fitted(A_ref), fitted(A_half)
    ratio = None if ell is None or ell_ref is None else ell / ell_ref
    what = "the finer solve's" if reference is not None else \
        "the homogeneous mean fabric's exact"
    if ratio is None:
        indicates, label = None, "amplitude below the floor: decay not measurable"
    elif ratio > PERSISTS:
        indicates = "hyperbolic"
        label = (f"no Saint-Venant decay: ℓ/λ = {ell / lam:.3g}, {ratio:.2f}× {what} "
                 f"{ell_ref / lam:.3g}")
    else:
        indicates = "elliptic"
        label = f"decays over ℓ/λ = {ell / lam:.3g} ({ratio:.2f}× {what} {ell_ref / lam:.3g})"
    amp_diff = float(np.max(np.abs(A[keep] - A_ref[keep]) / A_ref[keep])) if keep.any() \
        else None
    return {"side": g.side, "wavelength": lam, "periods": g.periods, "pressure": g.pressure,
            "thickness": g.thickness,
            "depths": z.tolist(), "amplitude": A.tolist(), "amplitude_exact": A_exact.tolist(),
            "amplitude_half_plane": A_half.tolist(),
            "variation": R.tolist(), "fitted_depths": int(keep.sum()),
            "decays": None if ell is None else bool(np.isfinite(ell)),
            "decay_length_over_wavelength": _over(ell, lam),
            "exact_decay_length_over_wavelength": _over(ell_exact, lam),
            "reference_decay_length_over_wavelength": _over(ell_ref, lam),
            "reference": "finer solve" if reference is not None else
            "exact: homogeneous mean fabric, layer of this thickness free at the bottom",
            "half_plane_decay_length_over_wavelength": _over(ell_half, lam),
            "variation_decay_length_over_wavelength": _over(ell_total, lam),
            "asymptotic_decay_length_over_wavelength": _over(asymptotic_decay_length(FL, lam), lam),
            "ratio_to_exact": None if ratio is None or not np.isfinite(ratio) else ratio,
            "amplitude_difference": amp_diff,
            "mean_fabric_local": list(FL),
            "indicates": indicates, "label": label}
