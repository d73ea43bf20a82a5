"""Fabric estimator ``contact``: F from the contact (branch) fabric (docs/theory.md §3).

``F ≈ ξ² d² · F̂_C``, with ``F̂_C(r) = Σ_c W ℓ^c ℓ^c / Σ_c W |ℓ^c|²`` the coarse-grained
contact fabric normalised to unit trace and ``ξ² = ((z̄ - 2) φ (1 - x0))^{-1}`` the paper's
estimate of tr F in units of a grain diameter d squared. ``d`` (the length unit of ξ²) is the
mean grain diameter by default (docs/theory.md §1) or the small-grain diameter (``unit =
"small-diameter"``: the theory note measured tr F within 5–10 % of ξ² only in that unit); for
grains without radii (polygons) it is the mean branch length. The result is in the packing's
length units squared.

Orientation (docs/theory.md §3, the known discrepancy): ``orientation = "aligned"`` (default) uses
F̂_C itself, which is how both tensors transform under an affine map; ``"rotated"`` uses the
paper's ``ε·F̂_C·ε^T`` (principal axes turned by 90°). When the network has loops the summary
reports the angle between F(loop) and F(contact) and ``tr F(loop) / (ξ² d²)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from workbench import Context, hookimpl
from workbench.errors import FabricError
from workbench.grains.coarse_grain import SmoothField, make_kernel
from workbench.grains.network import ContactNetwork

from .loop import (
    GrainFabricEstimator,
    GrainFabricField,
    GrainFabricParams,
    _outer_comps,
    axis_angle_between,
    frame_networks,
    loop_field,
    principal_angle,
    resolve_width,
    time_average,
)


class ContactParams(GrainFabricParams):
    orientation: Literal["aligned", "rotated"] = "aligned"
    #: area fraction φ; default from the radii (disks) or the packing's provenance
    phi: float | None = None
    #: length unit d of ξ²
    unit: Literal["mean-diameter", "small-diameter"] = "mean-diameter"


def area_fraction(network: ContactNetwork, phi: float | None = None) -> float:
    """φ: given, else Σ π r² over the region's area (disks), else the packing's provenance
    ``area_fraction`` (synthetic packings)."""
    if phi is not None:
        if not 0 < phi <= 1:
            raise FabricError(f"[fabric] phi must be in (0, 1], got {phi}")
        return float(phi)
    pk = network.packing
    if pk.radii is not None:
        return float(np.pi * np.sum(pk.radii ** 2) / network.region_area())
    if "area_fraction" in pk.provenance:
        return float(pk.provenance["area_fraction"])
    raise FabricError("the contact estimator needs the area fraction φ: the packing has no "
                      "radii and no provenance area_fraction; give [fabric] phi")


def xi2_estimate(z_mean: float, phi: float, x0: float) -> float:
    """ξ² = ((z̄ - 2) φ (1 - x0))^{-1}, in grain diameters squared (docs/theory.md §3)."""
    den = (z_mean - 2.0) * phi * (1.0 - x0)
    if not den > 0:
        raise FabricError(f"ξ² = 1/((z̄ - 2) φ (1 - x0)) is undefined for z̄ = {z_mean:.4g}, "
                          f"φ = {phi:.4g}, x0 = {x0:.4g} (needs z̄ > 2, φ > 0, x0 < 1)")
    return float(1.0 / den)


class ContactFabricField(GrainFabricField):
    """ξ² d² F̂_C (aligned) or ξ² d² ε·F̂_C·ε^T (rotated), with the numbers behind it."""

    def __init__(self, network, kernel, M, field, scale, rotate, info: dict):
        super().__init__(network, kernel, M, field, scale=scale, rotate=rotate)
        self.info = info
        self.loop_weighting = info.get("loop_weighting", "contacts")

    def summary(self, points: np.ndarray) -> dict:
        out = super().summary(points)
        out.update(self.info)
        net = self.network
        if net.N_L > 0:
            lf = loop_field(net, self.kernel, self.M, self.loop_weighting)
            Fl = lf.values(np.asarray(points, float)).mean(0)
            Fc = np.array([[out["mean"][0], out["mean"][1]], [out["mean"][1], out["mean"][2]]])
            out["loop_comparison"] = {
                "loop_mean": [float(Fl[0, 0]), float(Fl[0, 1]), float(Fl[1, 1])],
                "axis_angle_deg": axis_angle_between(Fl, Fc),
                # the angle means little when F is nearly isotropic: judge it by this ratio
                "loop_eigenvalue_ratio": float(np.linalg.eigvalsh(Fl)[1]
                                               / np.linalg.eigvalsh(Fl)[0]),
                "loop_major_axis_deg": principal_angle(Fl),
                "trF_loop_over_xi2": float(np.trace(Fl) / self.scale),
                "max_component_difference_unit_trace": float(np.abs(
                    Fl / np.trace(Fl) - Fc / np.trace(Fc)).max()),
            }
        return out


class ContactEstimator(GrainFabricEstimator):
    name = "contact"
    description = ("F ≈ ξ² × unit-trace contact fabric, ξ² from z̄, φ, x0 (aligned, or the "
                   "paper's ε-rotated form)")
    Params = ContactParams

    def estimate(self, params: ContactParams, context: Context) -> ContactFabricField:
        nets = frame_networks(context.packing, params)
        net = nets[-1]
        if any(n.N_C == 0 for n in nets):
            raise FabricError("the packing has no force-bearing contacts")
        w, M = resolve_width(net, params.M, params.kernel_width, params.kernel)
        kernel = make_kernel(params.kernel, w)
        s = net.summary()
        phi = area_fraction(net, params.phi)
        xi2 = xi2_estimate(s["z_mean"], phi, s["x0"])
        d, what = net.grain_diameter(params.unit)
        b = np.concatenate([n.branch for n in nets])   # frames pooled: a time average
        pk = net.packing
        field = SmoothField(np.concatenate([n.contact_points for n in nets]), _outer_comps(b),
                            (b * b).sum(1), kernel, box=pk.box, periodic=pk.periodic,
                            tilt=pk.tilt)
        info = {"xi2_estimate": xi2, "xi2_length_unit": what, "length_unit_value": d,
                "xi2_packing_units": xi2 * d * d, "phi": phi, "z_mean": s["z_mean"],
                "x0": s["x0"], "orientation": params.orientation,
                "loop_weighting": params.weighting}
        out = ContactFabricField(net, kernel, M, field, scale=xi2 * d * d,
                                 rotate=params.orientation == "rotated", info=info)
        out.time_average = time_average(nets)
        return out


@hookimpl
def stressgeo_fabric_estimators():
    return [ContactEstimator]
