"""The point-load response probe (docs/theory.md §6, level 3).

The experiment of Geng et al. (2001), Serero et al. (2001), Atman et al. (2005): a narrow
patch of pressure on one side of a layer, balanced by a reaction on the opposite side, the
other sides free; the normal stress across the layer at several depths z shows how load
spreads. Elastic-like (elliptic) transmission: peaks whose width w grows like z, so w/x_p
stays constant. Hyperbolic: rays x_p ∝ ±c z whose width grows slower than z (w/x_p → 0).
Two peaks alone do not prove hyperbolicity (anisotropic elasticity makes them too).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.continuum import response, spread
from workbench.continuum.boundary_data import TractionBoundaryData
from workbench.geometry.domain import Domain, Piece

# side -> (axis along the side, axis of depth, direction of depth into the layer, opposite)
SIDES = {"top": (0, 1, -1, "bottom"), "bottom": (0, 1, 1, "top"),
         "left": (1, 0, 1, "right"), "right": (1, 0, -1, "left")}


@dataclass(frozen=True)
class ProbeGeometry:
    side: str
    along: int            # coordinate index along the loaded side
    depth_axis: int       # coordinate index across the layer
    inward: int           # +1 / -1: direction of increasing depth
    a0: float             # extent of the loaded side along `along`
    a1: float
    surface: float        # coordinate of the loaded side on `depth_axis`
    thickness: float
    centre: float         # patch centre along the side
    width: float
    force: float

    def point(self, a: np.ndarray, z: np.ndarray) -> np.ndarray:
        pts = np.empty((np.size(a), 2))
        pts[:, self.along] = a
        pts[:, self.depth_axis] = self.surface + self.inward * z
        return pts


def geometry(domain: Domain, side: str, width: float, force: float,
             position: float) -> ProbeGeometry:
    along, depth_axis, inward, _ = SIDES[side]
    x0, y0, x1, y1 = domain.params["bounds"]
    lo, hi = (x0, y0), (x1, y1)
    a0, a1 = lo[along], hi[along]
    surface = hi[depth_axis] if inward < 0 else lo[depth_axis]
    return ProbeGeometry(side, along, depth_axis, inward, a0, a1, surface,
                         hi[depth_axis] - lo[depth_axis], a0 + position * (a1 - a0), width,
                         force)


def boundary_data(domain: Domain, g: ProbeGeometry) -> TractionBoundaryData:
    """Boundary data of the probe's balanced loads (see tractions)."""
    return TractionBoundaryData(domain, tractions(domain, g))


class PatchPressure:
    """Pressure P on |a - centre| ≤ width/2 of the loaded side, pushing into the layer."""

    def __init__(self, g: ProbeGeometry):
        self.g = g
        self.pressure = g.force / g.width

    def __call__(self, points, piece: Piece, u):
        a = points[:, self.g.along]
        on = np.abs(a - self.g.centre) <= 0.5 * self.g.width
        return self.pressure * on[:, None] * piece.normal(u)

    def breakpoints(self, piece: Piece) -> list[float]:
        """The patch edges on the piece (so integrals across the jumps stay exact)."""
        g = self.g
        edges = g.point(np.array([g.centre - 0.5 * g.width, g.centre + 0.5 * g.width]),
                        np.zeros(2))
        u, dist = piece.locate(edges)
        return [float(v) for v, d in zip(u, dist, strict=True) if d < 1e-9 * piece.length]


class LinearReaction:
    """The opposite side's pressure p(a) = force/L + b (a - a_mid) that balances the patch's
    force and moment."""

    def __init__(self, g: ProbeGeometry):
        self.g = g
        length = g.a1 - g.a0
        self.mid = 0.5 * (g.a0 + g.a1)
        self.mean = g.force / length
        self.slope = 12.0 * g.force * (g.centre - self.mid) / length**3

    def __call__(self, points, piece: Piece, u):
        a = points[:, self.g.along]
        return (self.mean + self.slope * (a - self.mid))[:, None] * piece.normal(u)


def tractions(domain: Domain, g: ProbeGeometry) -> dict:
    """The probe's balanced loads by part: patch on the loaded side, reaction opposite."""
    return {g.side: PatchPressure(g), SIDES[g.side][3]: LinearReaction(g)}


def default_depths(g: ProbeGeometry) -> list[float]:
    return list(np.linspace(0.1, 0.5, 9) * g.thickness)


def _fit_exponent(z: np.ndarray, v: np.ndarray) -> float | None:
    ok = np.isfinite(v) & (v > 0)
    if ok.sum() < 3:
        return None
    return float(np.polyfit(np.log(z[ok]), np.log(v[ok]), 1)[0])


def profiles(stress_at, g: ProbeGeometry, depths, samples: int = 801):
    """The grid a along the side, the depths z and σ_nn(a; z) (len(z), len(a)): σ_yy for
    top/bottom, σ_xx for left/right, all depths in one evaluation."""
    a = np.linspace(g.a0, g.a1, samples)
    z = np.asarray(depths, dtype=float)
    pts = np.concatenate([g.point(a, np.full(samples, zk)) for zk in z])
    return a, z, stress_at(pts)[:, g.depth_axis].reshape(len(z), samples)


def analyse(stress_at, g: ProbeGeometry, depths: list[float], samples: int = 801,
            prominence: float = 0.1, anisotropy: float = 1.0) -> dict:
    """analyse_profiles of the stress field's normal-stress profiles."""
    return analyse_profiles(*profiles(stress_at, g, depths, samples), g, prominence, anisotropy)


def analyse_profiles(a: np.ndarray, z: np.ndarray, profiles: np.ndarray, g: ProbeGeometry,
                     prominence: float = 0.1, anisotropy: float = 1.0) -> dict:
    """Peaks per depth, tracks across depths, width fits with the patch allowed for, the
    RMS lateral spread (spread.py), which labels the response, and the tensile part of the
    normal-stress profile σ_nn(a; z) across the layer (response.py). ``anisotropy``:
    λmin/λmax of the (mean) fabric, which sets how deep a peak must be followed before its
    width tells a ray from an anisotropic beam."""
    da = a[1] - a[0]
    rows = response.find_peaks_rows(a, profiles, z, g.centre, prominence)
    tracks = [response.describe_track(rows, t, g.width, da)
              for t in response.link_tracks(rows)]
    for t in tracks:
        t["label"] = response.track_label(t)
    width = np.array([np.mean(r["widths"]) if r["widths"] else np.nan for r in rows])
    outer = np.array([max((abs(o) for o in r["offsets"]), default=np.nan) for r in rows])
    resolved = outer > 2 * da
    offset_exp = _fit_exponent(z[resolved], outer[resolved]) if resolved.sum() >= 3 else None
    fit = response.fit_width(z, width)
    ratio = width / np.where(resolved, outer, np.nan)
    tensile = profiles < -1e-3 * np.abs(profiles).max()
    moments = spread.classify(rows, tracks, z, a, profiles, g.centre, g.width, anisotropy)
    indicates, pattern = moments.pop("indicates"), moments.pop("pattern")
    long = [t for t in tracks if t["kind"] != "short"]
    label = f"{pattern} ({'; '.join(t['label'] for t in long) or 'no track'})"
    return {
        "side": g.side, "width": g.width, "force": g.force, "centre": g.centre,
        "depths": rows,
        "tracks": tracks,
        "spread": moments,
        "peaks_median": float(np.median([r["peaks"] for r in rows])),
        "width_exponent": None if fit is None else fit["beta"],
        "width_fit": fit,
        "width_exponent_without_patch": _fit_exponent(z, width),
        "rms_width_exponent": None if moments["rms_fit"] is None
        else moments["rms_fit"]["beta"],
        "offset_exponent": offset_exp,
        "width_over_offset": [None if not np.isfinite(v) else float(v) for v in ratio],
        "negative_fraction": float(tensile.mean()),
        "min_normal_stress_ratio": float(profiles.min() / np.abs(profiles).max()),
        "pattern": pattern,
        "indicates": indicates,
        "label": label,
    }


def flamant_normal_stress(x: np.ndarray, z: np.ndarray, force: float) -> np.ndarray:
    """σ_zz under a point force on an isotropic elastic half-plane (Flamant), compressive
    positive: 2F z³ / (π (x² + z²)²)."""
    return 2 * force * z**3 / (np.pi * (x**2 + z**2) ** 2)
