"""Continuum figures: stress, ψ, fabric and the verdict's maps.

Every function takes a :class:`Scene` (the run's fields sampled once on one raster) and returns
a matplotlib figure, or None when the run has nothing to draw for it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from workbench.continuum.fabric import eigenvalues
from workbench.plugin.capabilities import GrainFabric

from .plot_map import MeshSampler, Raster, draw_map, new_figure, raster_for
from .plot_scale import choose_scale

SIGMA = {"xx": r"$\sigma_{xx}$", "yy": r"$\sigma_{yy}$", "xy": r"$\sigma_{xy}$"}


@dataclass
class Scene:
    """A run's fields on one pixel raster, computed on first use and shared by the figures."""

    result: object
    pixels: int = 240
    width_in: float = 11.0
    cmaps: dict = field(default_factory=dict)

    @cached_property
    def domain(self):
        return self.result.domain

    @cached_property
    def raster(self) -> Raster:
        return raster_for(self.domain, self.pixels)

    @cached_property
    def points(self) -> np.ndarray:
        return self.raster.points

    @cached_property
    def aspect(self) -> float:
        x0, y0, x1, y1 = self.domain.bbox
        return (y1 - y0) / (x1 - x0)

    @cached_property
    def sample_mesh(self):
        return self.result.solution.sample_mesh()

    @cached_property
    def sampler(self) -> MeshSampler:
        return MeshSampler(self.sample_mesh.points, self.sample_mesh.cells, self.points)

    @cached_property
    def stress(self) -> np.ndarray:
        """(M, 3) σxx, σyy, σxy at the raster points (compression positive)."""
        s = self.sample_mesh.stress
        return np.column_stack([self.sampler(s[:, k]) for k in range(3)])

    @cached_property
    def psi(self) -> np.ndarray:
        return self.sampler(self.sample_mesh.psi)

    @cached_property
    def fabric_raster(self) -> Raster:
        """The raster for fabric maps: a coarse-grained fabric carries nothing below its
        kernel width, so a few pixels per width suffice (and kernel sums cost per point)."""
        lcg = float(self.result.fabric.coarse_graining_scale or 0.0)
        if lcg <= 0:
            return self.raster
        x0, y0, x1, y1 = self.domain.bbox
        n = int(min(self.pixels, max(40, np.ceil(4 * max(x1 - x0, y1 - y0) / lcg))))
        return self.raster if n >= self.pixels else raster_for(self.domain, n)

    @cached_property
    def fabric(self):
        return self.result.fabric.evaluate(self.fabric_raster.points)

    def stress_on(self, raster: Raster) -> np.ndarray:
        if raster is self.raster:
            return self.stress
        s = self.sample_mesh.stress
        sampler = self.sampler.at(raster.points)
        return np.column_stack([sampler(s[:, k]) for k in range(3)])

    @cached_property
    def loaded(self) -> set[str]:
        return loaded_parts(self.result)

    @property
    def name(self) -> str:
        return self.result.case.name

    def map(self, fig, ax, values, group, label, title, signed=True, raster=None,
            reference=0.0, cap=None):
        raster = raster or self.raster
        scale = choose_scale(values, group, self.cmaps, signed=signed, reference=reference,
                             cap=cap)
        return draw_map(fig, ax, raster, raster.image(values), scale, label, title,
                        self.domain, self.loaded)


def loaded_parts(result) -> set[str]:
    """Boundary parts that carry a load (drawn thick in every map)."""
    m = result.case.model
    if m.probe is not None:
        return {m.probe.side}
    loading = m.loading
    if loading is None:
        return set()
    if loading.kind == "traction":
        return set(loading.tractions)
    return set(result.domain.parts)


def principal(stress: np.ndarray):
    """Principal stresses σ1 ≥ σ2 and the unit direction of σ1, per row (σxx, σyy, σxy)."""
    p = 0.5 * (stress[:, 0] + stress[:, 1])
    tau = np.hypot(0.5 * (stress[:, 0] - stress[:, 1]), stress[:, 2])
    theta = 0.5 * np.arctan2(2 * stress[:, 2], stress[:, 0] - stress[:, 1])
    return p + tau, p - tau, np.column_stack([np.cos(theta), np.sin(theta)])


def _crosses(ax, scene: Scene, across: int = 18) -> None:
    """Principal stress crosses on a coarse grid: arms along the principal directions, length
    ∝ |σ_i|, red for compression and blue for tension."""
    from matplotlib.collections import LineCollection

    x0, y0, x1, y1 = scene.domain.bbox
    h = max(x1 - x0, y1 - y0) / across
    r = scene.raster
    ix = np.clip(np.round((np.arange(x0 + h / 2, x1, h) - r.xs[0]) / (r.xs[1] - r.xs[0])), 0,
                 len(r.xs) - 1).astype(int)
    iy = np.clip(np.round((np.arange(y0 + h / 2, y1, h) - r.ys[0]) / (r.ys[1] - r.ys[0])), 0,
                 len(r.ys) - 1).astype(int)
    index = np.full(r.inside.shape, -1)
    index[r.inside] = np.arange(int(r.inside.sum()))
    pick = index[np.ix_(iy, ix)].ravel()
    pick = pick[pick >= 0]
    s = scene.stress[pick]
    ok = np.isfinite(s).all(axis=1)
    pick, s = pick[ok], s[ok]
    if len(pick) == 0:
        return
    s1, s2, d1 = principal(s)
    d2 = np.column_stack([-d1[:, 1], d1[:, 0]])
    # arm length ∝ |σ_i| up to the 95th percentile (a point load's patch would shrink the rest)
    top = max(np.percentile(np.abs(np.concatenate([s1, s2])), 95), 1e-300)
    c = scene.points[pick]
    segs, colours = [], []
    for sv, d in ((s1, d1), (s2, d2)):
        half = (0.45 * h * np.minimum(np.abs(sv) / top, 1.0))[:, None] * d
        segs.append(np.stack([c - half, c + half], axis=1))
        colours.append(np.where(sv >= 0, "black", "#0571b0"))
    ax.add_collection(LineCollection(np.concatenate(segs), colors=np.concatenate(colours),
                                     linewidths=1.2, zorder=5))


def _blank_map(fig, ax, scene: Scene, title: str) -> None:
    """Axes like a map's (same size, outline, limits) without a field, for glyphs."""
    from .plot_map import colour_axis, draw_outline

    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_aspect("equal")
    colour_axis(fig, ax).axis("off")
    draw_outline(ax, scene.domain, scene.loaded)
    x0, x1, y0, y1 = scene.raster.extent
    pad = 0.02 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)


def stress_figure(scene: Scene):
    """σ components, pressure, maximum shear and principal directions."""
    if scene.result.solution is None:
        return None
    s = scene.stress
    p = 0.5 * (s[:, 0] + s[:, 1])
    tau = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
    fig, axes = new_figure(6, 2, scene.aspect, scene.width_in,
                           f"{scene.name}: continuum stress (compression positive)")
    # each component is judged against the size of the whole stress: a σxy of round-off
    # beside an O(1) σxx is stated as zero, not painted
    ref = float(np.nanmax(np.abs(s))) if np.isfinite(s).any() else 0.0
    for ax, (k, c) in zip(axes, enumerate(("xx", "yy", "xy")), strict=False):
        scene.map(fig, ax, s[:, k], "stress", SIGMA[c], SIGMA[c], reference=ref)
    scene.map(fig, axes[3], p, "stress", r"$p$", r"pressure $p = (\sigma_{xx}+\sigma_{yy})/2$",
              reference=ref)
    scene.map(fig, axes[4], tau, "shear", r"$\tau$",
              r"maximum shear $\tau = \sqrt{(\sigma_{xx}-\sigma_{yy})^2/4+\sigma_{xy}^2}$",
              signed=False, reference=ref)
    _blank_map(fig, axes[5], scene, "principal stresses (black compression, blue tension)")
    _crosses(axes[5], scene)
    return fig


def fabric_figure(scene: Scene, background: str = "trace"):
    """Ellipses of F (principal axes ∝ eigenvalues) over tr F, and F's anisotropy."""
    if scene.result.fabric is None:
        return None
    F = scene.fabric.F
    lmin, lmax = eigenvalues(F)
    tr = F[:, 0, 0] + F[:, 1, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        aniso = np.where(lmax + lmin != 0, (lmax - lmin) / (lmax + lmin), np.nan)
    fig, axes = new_figure(2, 2, scene.aspect, scene.width_in, f"{scene.name}: fabric F")
    if background == "anisotropy":
        first = (aniso, "ratio", r"$(\lambda_{max}-\lambda_{min})/\mathrm{tr}\,F$", False)
    else:
        first = (tr, "fabric", r"$\mathrm{tr}\,F$", True)
    fr = scene.fabric_raster
    scene.map(fig, axes[0], first[0], first[1], first[2],
              f"{first[2]} with the ellipses of F", signed=first[3], raster=fr)
    _ellipses(axes[0], scene, F, lmin, lmax)
    scene.map(fig, axes[1], lmin / np.where(lmax != 0, lmax, np.nan), "ratio",
              r"$\lambda_{min}/\lambda_{max}$",
              r"$\lambda_{min}/\lambda_{max}$ of F (1 isotropic, $\leq 0$ indefinite)",
              signed=True, raster=fr)
    return fig


def _ellipses(ax, scene: Scene, F, lmin, lmax, across: int = 14) -> None:
    from matplotlib.collections import EllipseCollection

    x0, y0, x1, y1 = scene.domain.bbox
    h = max(x1 - x0, y1 - y0) / across
    gx, gy = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h))
    c = np.column_stack([gx.ravel(), gy.ravel()])
    c = c[scene.domain.contains(c)]
    if len(c) == 0:
        return
    fs = scene.result.fabric.evaluate(c).F
    a, b = eigenvalues(fs)
    top = max(np.abs(b).max(), 1e-300)
    angle = np.degrees(0.5 * np.arctan2(2 * fs[:, 0, 1], fs[:, 0, 0] - fs[:, 1, 1]))
    w = 0.9 * h * np.abs(b) / top
    hh = 0.9 * h * np.abs(a) / top
    ax.add_collection(EllipseCollection(w, hh, angle, units="xy", offsets=c,
                                        offset_transform=ax.transData, facecolors="none",
                                        edgecolors="black", linewidths=0.8, zorder=5))


def psi_figure(scene: Scene, discrete=None):
    """ψ as a warped surface; beside it the discrete ψ (one planar facet per loop) when the
    grain-scale force solve ran."""
    if scene.result.solution is None:
        return None
    from matplotlib.figure import Figure

    cols = 2 if discrete is not None else 1
    fig = Figure(figsize=(scene.width_in if cols == 2 else scene.width_in * 0.6,
                          scene.width_in * 0.45))
    fig.suptitle(f"{scene.name}: Airy stress function ψ", fontsize=12)
    ax = fig.add_subplot(1, cols, 1, projection="3d")
    from .pv_cells import remove_gauge

    coarse = raster_for(scene.domain, 70)
    # each ψ less its own least-squares affine part (the gauge, which carries no stress)
    v, _ = remove_gauge(coarse.points, scene.sampler.at(coarse.points)(scene.sample_mesh.psi))
    v = coarse.image(v)
    if discrete is not None:
        polys, _ = discrete
        flat = np.concatenate(polys)
        dz, _ = remove_gauge(flat[:, :2], flat[:, 2])
        cuts = np.cumsum([len(q) for q in polys])[:-1]
        polys = [np.column_stack([q[:, :2], z]) for q, z in zip(polys, np.split(dz, cuts),
                                                                  strict=True)]
        heights = np.array([float(np.mean(q[:, 2])) if np.isfinite(h) else np.nan
                            for q, h in zip(polys, discrete[1], strict=True)])
        discrete = (polys, heights)
    X, Y = np.meshgrid(coarse.xs, coarse.ys)
    scale = choose_scale(v, "psi", scene.cmaps, signed=False)
    ax.plot_surface(X, Y, np.ma.masked_invalid(v), cmap=scale.cmap, vmin=scale.vmin,
                    vmax=scale.vmax, linewidth=0, antialiased=False, rstride=1, cstride=1)
    _axes3d(ax, "continuum ψ less its affine part", scene.aspect)
    if discrete is not None:
        ax2 = fig.add_subplot(1, 2, 2, projection="3d")
        _discrete_surface(ax2, discrete, scale)
        _axes3d(ax2, f"grains' ψ less its affine part ({int(np.isfinite(discrete[1]).sum())} "
                "loop facets)", scene.aspect)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.04, top=0.9, wspace=0.05)
    return fig


def _axes3d(ax, title: str, aspect: float) -> None:
    ax.set_box_aspect((1.0, min(max(aspect, 0.2), 5.0), 0.6))
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("ψ")
    ax.view_init(elev=28, azim=-60)


def _discrete_surface(ax, discrete, scale) -> None:
    """Facets (polygons over the loops' contact points, heights ψ there)."""
    import matplotlib as mpl
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    polys, heights = discrete
    keep = [k for k, h in enumerate(heights) if np.isfinite(h)]
    if not keep:
        return
    verts = [polys[k] for k in keep]
    h = np.array([heights[k] for k in keep])
    norm = mpl.colors.Normalize(scale.vmin, scale.vmax)   # the continuum's scale
    coll = Poly3DCollection(verts, facecolors=mpl.colormaps[scale.cmap](norm(h)),
                            edgecolors="none")
    ax.add_collection3d(coll)
    allv = np.concatenate(verts)
    ax.set_xlim(allv[:, 0].min(), allv[:, 0].max())
    ax.set_ylim(allv[:, 1].min(), allv[:, 1].max())
    ax.set_zlim(allv[:, 2].min(), allv[:, 2].max() + 1e-12)


def _verdict_maps(scene: Scene):
    """The verdict's per-sample maps as (raster, {name: values at raster.points}): the maps the
    classification reports (its own sample grid and regions) when it has them, else
    λmin/λmax and k* computed here from the fabric on the fabric raster (no regions)."""
    from workbench.continuum.verdict import largest_generalised_eigenvalue

    maps = scene.result.classification.numbers.get("maps")
    if isinstance(maps, dict) and {"x", "y", "inside"} <= set(maps):
        xs, ys = np.asarray(maps["x"], float), np.asarray(maps["y"], float)
        shape = (len(xs), len(ys))                       # ij order: x slowest
        inside = np.asarray(maps["inside"], bool).reshape(shape).T
        raster = Raster(xs, ys, inside)
        out = {}
        for key in ("min_eigenvalue_ratio", "k_star", "prediction_region"):
            if key in maps:
                v = np.array([np.nan if t is None else t for t in maps[key]], float)
                out[key] = v.reshape(shape).T[inside]
        return raster, out
    raster = scene.fabric_raster
    fs = scene.fabric
    lmin, lmax = eigenvalues(fs.F)
    scale = np.maximum(np.abs(lmin), np.abs(lmax))
    ratio = np.where(scale > 0, lmin / np.where(lmax != 0, lmax, 1.0), 0.0)
    kstar = np.zeros(len(ratio))
    definite = lmin > 0
    if definite.any():
        mu = largest_generalised_eigenvalue(fs.lap[definite], fs.F[definite])
        kstar[definite] = np.sqrt(np.maximum(mu, 0.0))
    return raster, {"min_eigenvalue_ratio": ratio, "k_star": kstar}


#: codes of the verdict's prediction_region map: (code, hatch, colour, name)
REGIONS = ((1, "////", "#d7301f", "resolved, fits in Ω"),
           (2, "....", "#525252", "shorter than coarse-graining"),
           (3, "xx", "#7a0177", "within ΔF noise"))


def verdict_figure(scene: Scene):
    """λmin/λmax; k* L/2π with the resolved, unresolved and noise regions; Coulomb margins."""
    c = scene.result.classification
    if c is None or scene.result.fabric is None:
        return None
    L = c.numbers["domain_scale_L"]
    raster, maps = _verdict_maps(scene)
    coulomb = coulomb_margin(scene, scene.fabric_raster)
    panels = 4 if coulomb is not None else 2
    fig, axes = new_figure(panels, 2, scene.aspect, scene.width_in,
                           f"{scene.name}: verdict {c.verdict}")
    scene.map(fig, axes[0], maps["min_eigenvalue_ratio"], "ratio",
              r"$\lambda_{min}/\lambda_{max}$",
              r"type: $\lambda_{min}/\lambda_{max}$ of F ($\leq 0$: not elliptic)", raster=raster)
    kl = maps["k_star"] * L / (2 * np.pi)
    regions = maps.get("prediction_region")
    # k* L/2π counts wavelengths across the domain: judged against one, a k* of round-off
    # (1e-14) is stated as zero instead of painted as stripes
    scene.map(fig, axes[1], kl, "wavenumber", r"$k^* L/2\pi$",
              r"dispersion: $k^* L/2\pi$" + (" and its regions" if regions is not None else ""),
              signed=False, raster=raster, reference=1.0)
    if regions is not None:
        _regions(axes[1], raster, regions)
    if coulomb is not None:
        scene.map(fig, axes[2], coulomb, "coulomb", r"$\min_\pm (G\cdot M_\pm):\sigma$",
                  "Coulomb margin (< 0 violated)", raster=scene.fabric_raster)
        _contour_zero(axes[2], scene.fabric_raster, coulomb)
        mobilised = mohr_coulomb_mobilised(scene)
        scene.map(fig, axes[3], mobilised, "mobilised", "mobilised friction",
                  "Mohr–Coulomb: mobilised friction (> 1 violated)", signed=False,
                  cap=mobilised_cap(mobilised))
        _contour_level(axes[3], scene.raster, mobilised, 1.0)
    return fig


def _regions(ax, raster: Raster, codes: np.ndarray) -> None:
    """Hatch the regions of the prediction map, with their area fractions in a legend."""
    from matplotlib.patches import Patch

    handles = []
    for code, hatch, colour, name in REGIONS:
        mask = codes == code
        label = f"{name}: {mask.mean():.1%}" if mask.any() else f"{name}: none"
        handles.append(Patch(facecolor="none", edgecolor=colour, hatch=hatch, label=label))
        if not mask.any():
            continue
        img = np.nan_to_num(raster.image(mask.astype(float)))
        ax.contourf(raster.xs, raster.ys, img, levels=[0.5, 1.5], colors="none",
                    hatches=[hatch])
        ax.contour(raster.xs, raster.ys, img, levels=[0.5], colors=colour, linewidths=1.0)
    # inside the map: below it, the next row of panels would cover it
    ax.legend(handles=handles, loc="upper right", fontsize=6.5, framealpha=0.85,
              handlelength=1.5, title="prediction regions (area)", title_fontsize=6.5)


def _contour_zero(ax, raster: Raster, values) -> None:
    _contour_level(ax, raster, values, 0.0)


def _contour_level(ax, raster: Raster, values, level: float) -> None:
    img = raster.image(values)
    finite = img[np.isfinite(img)]
    if finite.size == 0:
        return
    # +inf (mobilised friction where the mean stress is tensile) lies beyond any level
    img = np.where(np.isposinf(img), max(2.0 * float(finite.max()), 2.0 * abs(level) + 1.0),
                   img)
    if np.nanmin(img) < level < np.nanmax(img):
        ax.contour(raster.xs, raster.ys, img, levels=[level], colors="black", linewidths=0.9)


def mohr_coulomb_mobilised(scene: Scene) -> np.ndarray:
    """(σ1 - σ2)/((σ1 + σ2) sin φ) with tan φ = μ at the raster points: 1 on the Mohr–Coulomb
    envelope, above 1 where it is violated (theory.md §8); inf where the mean stress is not
    compressive. Not capped: the map's scale ends at :func:`mobilised_cap` and says so."""
    mu = scene.result.extra["coulomb"]["mu"]
    s = scene.stress
    dev = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
    mean = 0.5 * (s[:, 0] + s[:, 1])
    sin_phi = mu / np.sqrt(1.0 + mu * mu)
    with np.errstate(divide="ignore", invalid="ignore"):
        mob = np.where(mean > 0, dev / (sin_phi * mean), np.inf)
    return mob


#: the mobilised-friction map's scale reaches at least 2 (twice the envelope) and at most 10;
#: beyond (and where the mean stress is tensile: infinite) it is clipped and says so
MOBILISED_RANGE = (2.0, 10.0)


def mobilised_cap(mobilised: np.ndarray) -> float:
    """Where the mobilised-friction scale ends: the largest finite value, kept within
    :data:`MOBILISED_RANGE` (so the whole field reads, and the envelope 1 lies on the bar)."""
    finite = mobilised[np.isfinite(mobilised)]
    top = float(finite.max()) if finite.size else MOBILISED_RANGE[0]
    return min(max(top, MOBILISED_RANGE[0]), MOBILISED_RANGE[1])


def coulomb_margin(scene: Scene, raster: Raster):
    """min over ± of (G·M±):σ at the raster points (theory.md §8), or None when the run has
    no normal fabric, friction or stress."""
    from workbench.continuum.validity import coulomb_check

    r = scene.result
    fabric = r.fabric
    mu = r.extra.get("coulomb", {}).get("mu")
    if r.solution is None or not isinstance(fabric, GrainFabric) or not mu:
        return None
    s = scene.stress_on(raster)
    pts = raster.points
    ok = np.isfinite(s).all(axis=1)
    out = np.full(len(s), np.nan)
    check = coulomb_check(pts[ok], s[ok], fabric.normal_fabric(pts[ok]), mu)
    out[ok] = np.minimum(check["values"]["plus"], check["values"]["minus"])
    return out
