"""Figures drawn with pyvista off-screen: σ and its principal directions on the solution's own
mesh (high-order cells as VTK Lagrange cells, their curved edges drawn), ψ as warped surfaces
(continuum and grains side by side, each less its affine gauge), and the packing (grains as
disk glyphs, force chains as tubes, loops as polygons), all by whole-array filters so that a
packing of 10⁵ grains draws in about a second.

A figure is a grid of panels, each rendered by the run's one plotter (:mod:`.pv_window`) and
placed in one RGB image; colour scales are :func:`.plot_scale.choose_scale`'s, so a constant
field is stated as a value and a clipped range is marked as in the matplotlib charts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import pv_cells
from .plot_scale import (
    Scale,
    choose_scale,
    constant_text,
    describe_clip,
    diverging_colours,
    format_value,
    scale_ticks,
)

TITLE_PX, BAR_PX, GAP = 34, 86, 6
LOADED, OUTLINE = "#222222", "#555555"


def parallel_camera(p, bbox, map_w: float, map_h: float, h: float, bottom: float) -> None:
    """A flat view of bbox filling a map of map_w × map_h pixels in a panel h pixels high,
    with TITLE_PX above the map and ``bottom`` pixels below it."""
    x0, y0, x1, y1 = bbox
    s = max((x1 - x0) / map_w, (y1 - y0) / map_h)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    fy = cy + s * (TITLE_PX - bottom) / 2
    cam = p.camera
    cam.parallel_projection = True
    cam.focal_point = (cx, fy, 0.0)
    cam.position = (cx, fy, 10.0 * max(x1 - x0, y1 - y0))
    cam.up = (0.0, 1.0, 0.0)
    cam.parallel_scale = s * h / 2
    p.renderer.ResetCameraClippingRange()


@dataclass
class Figure:
    """A rendered figure: its image and what each panel drew (the numbers tests read)."""

    image: np.ndarray
    panels: list[dict]

    def savefig(self, path, **_) -> None:
        from PIL import Image

        Image.fromarray(self.image).save(path, format="png", compress_level=4)

    def clear(self) -> None:
        self.image = self.image[:0]


def _lut(scale: Scale, pv, n: int = 256):
    """The scale's colour table: a centred scale samples the diverging map so that zero is
    its middle colour and each side spans its own extreme (the bar stays linear in value,
    so both sides carry ticks)."""
    import matplotlib as mpl
    from matplotlib.colors import ListedColormap

    if scale.centred:
        return ListedColormap(diverging_colours(scale, n))
    return mpl.colormaps[scale.cmap].resampled(n)


def _grid(scene, pv):
    """The sample mesh as a pyvista grid (Lagrange triangles for a high-order solution)."""
    mesh = scene.sample_mesh
    cells, types = pv_cells.cell_arrays(mesh)
    pts = np.column_stack([mesh.points[:, :2], np.zeros(len(mesh.points))])
    return pv.UnstructuredGrid(cells, types, pts)


class Painter:
    """Panels of one figure on the run's plotter."""

    def __init__(self, scene, width_px: int, cols: int, title: str):
        from .pv_window import canvas

        self.scene, self.cv = scene, canvas()
        self.pv = self.cv.pv
        self.cols, self.width = cols, int(width_px)
        self.title = title
        self.images: list[np.ndarray] = []
        self.panels: list[dict] = []
        self.view = None
        x0, y0, x1, y1 = scene.domain.bbox
        self.bbox = (x0, y0, x1, y1)
        self.pw = self.width // cols
        aspect = min(max((y1 - y0) / (x1 - x0), 0.2), 2.0)
        self.map_h = int(round((self.pw - 2 * GAP) * aspect))
        self.ph = self.map_h + TITLE_PX + BAR_PX

    # -- scene pieces ---------------------------------------------------------------------
    def outline(self, p) -> None:
        """The domain's boundary, loaded parts thick."""
        loaded = self.scene.loaded
        for thick in (False, True):
            lines = [piece.point(np.linspace(0.0, 1.0, 96)) for piece in self.scene.domain.pieces
                     if (piece.part in loaded) == thick]
            if lines:
                p.add_mesh(_polylines(self.pv, lines, 0.01), color=LOADED if thick else OUTLINE,
                           line_width=4 if thick else 1.5, render=False)

    def edges(self, p, curves: np.ndarray) -> None:
        if len(curves):
            p.add_mesh(_polylines(self.pv, curves, 0.005), color="#6e6e6e", line_width=1.0,
                       render=False)

    def text(self, p, title: str, position="upper_edge", size: int | None = None) -> None:
        fit = int(0.95 * self.pw / max(max(len(t) for t in title.splitlines()), 1))
        add_text(p, self.cv.font, title, position, min(size or 11, fit), (self.pw, self.ph))

    def flat_camera(self, p) -> None:
        parallel_camera(p, self.bbox, self.pw - 2 * GAP, self.map_h, self.ph, BAR_PX)

    # -- panels ---------------------------------------------------------------------------
    def field(self, surface, name: str, values: np.ndarray, scale: Scale, label: str,
              title: str, curves=None, extra=None) -> None:
        """One field on the mesh with its colour bar below (or its value, when constant)."""
        p = self.cv.start(self.pw, self.ph)
        drawn = {"title": title, "label": label, "constant": scale.constant,
                 "clipped": scale.extend, "range": (scale.vmin, scale.vmax)}
        if scale.constant is not None or scale.empty:
            p.add_mesh(surface, color="#ececec", lighting=False, render=False)
            text = constant_text(label, scale)
            self.text(p, text, (int(self.pw * 0.06), int(BAR_PX * 0.15)), 10)
            drawn["text"] = text
        else:
            ticks = scale_ticks(scale)
            kw = clip_colours(scale)
            p.add_mesh(surface, scalars=name, cmap=_lut(scale, self.pv),
                       clim=(scale.vmin, scale.vmax), lighting=False, show_scalar_bar=False,
                       interpolate_before_map=True, render=False, **kw)
            colour_bar(p, self.cv.font, ticks, scale, BAR_PX / self.ph)
            clip = describe_clip(scale)
            if clip:
                self.text(p, clip, (int(self.pw * 0.06), 4), 8)
            drawn["ticks"] = ticks
            drawn["clip_text"] = clip
        if curves is not None:
            self.edges(p, curves)
        if extra is not None:
            extra(p)
        self.outline(p)
        self.text(p, title)
        self.flat_camera(p)
        self.images.append(self.cv.image())
        self.panels.append(drawn)

    def glyphs(self, surface, title: str, draw) -> None:
        """A panel of glyphs over the domain drawn light grey (no colour bar)."""
        p = self.cv.start(self.pw, self.ph)
        p.add_mesh(surface, color="#f0f0f0", lighting=False, render=False)
        draw(p)
        self.outline(p)
        self.text(p, title)
        self.flat_camera(p)
        self.images.append(self.cv.image())
        self.panels.append({"title": title})

    def figure(self) -> Figure:
        """The panels in a grid under the figure's title."""
        cols = self.cols
        rows = (len(self.images) + cols - 1) // cols
        p = self.cv.start(self.width, TITLE_PX + 6)
        add_text(p, self.cv.font, self.title, "upper_edge", 12, (self.width, TITLE_PX + 6))
        head = self.cv.image()
        h = self.images[0].shape[0] if self.images else 0
        out = np.full((head.shape[0] + rows * h, self.width, 3), 255, np.uint8)
        out[: head.shape[0]] = head[:, : self.width, :3]
        for k, img in enumerate(self.images):
            r, c = divmod(k, cols)
            y = head.shape[0] + r * h
            out[y:y + img.shape[0], c * self.pw:c * self.pw + img.shape[1]] = img[..., :3]
        return Figure(out, self.panels)


def clip_colours(scale: Scale) -> dict:
    """Colours of the values beyond a clipped scale's ends (the bar shows them as swatches):
    darker than the map's top, lighter than its bottom."""
    kw = {}
    if scale.extend in ("max", "both"):
        kw["above_color"] = "#3b3b3b"
    if scale.extend in ("min", "both"):
        kw["below_color"] = "#c6dbef"
    return kw


def add_text(p, font, text: str, position, size: int, window=(0, 0)) -> None:
    """Black text of a fixed size in the Greek-capable font, added without a render;
    ``position`` is a pixel (x, y) or "upper_edge" (centred under the top of a ``window``
    of this (width, height))."""
    size = max(int(size), 6)
    centred = position == "upper_edge"
    if centred:
        position = (window[0] / 2, window[1] - 2.2 * size - 6)
    actor = p.add_text(text, position=position, font_size=size, color="black",
                       font_file=font, render=False)
    if centred:
        actor.GetTextProperty().SetJustificationToCentered()


def colour_bar(p, font, ticks: list[float], scale: Scale, height: float) -> None:
    """A horizontal colour bar under the map, its labels at ``ticks`` (both sides of a
    centred scale), arrows for clipped ends."""
    from vtkmodules.vtkCommonCore import vtkDoubleArray

    from .pv_window import style_text

    bar = p.add_scalar_bar(title="", vertical=False, position_x=0.1, position_y=0.09,
                           width=0.8, height=height * 0.42, n_labels=max(len(ticks), 2),
                           fmt="%.3g",
                           render=False,
                           above_label="" if scale.extend in ("max", "both") else None,
                           below_label="" if scale.extend in ("min", "both") else None)
    values = vtkDoubleArray()
    for t in ticks:
        values.InsertNextValue(t)
    bar.SetCustomLabels(values)
    bar.SetUseCustomLabels(True)
    bar.SetLabelFormat("%-6.3g")
    style_text(bar.GetLabelTextProperty(), font, 13)
    bar.UnconstrainedFontSizeOn()


def _polylines(pv, lines, lift: float = 0.0):
    """Polylines (a list or an array of point arrays) as one PolyData, lifted above z = 0."""
    if isinstance(lines, np.ndarray):
        lens = np.full(len(lines), lines.shape[1])
        pts = lines[..., :2].reshape(-1, 2)
    else:
        lens = np.array([len(q) for q in lines])
        pts = np.concatenate([np.asarray(q)[:, :2] for q in lines])
    pts = np.column_stack([pts, np.full(len(pts), lift)])
    return pv.PolyData(pts, lines=pv_cells.flat_cells(lens))


def _stress_scale_reference(s: np.ndarray) -> float:
    finite = np.abs(s[np.isfinite(s)])
    return float(finite.max()) if finite.size else 0.0


def stress_figure(scene, width_px: int):
    """σxx, σyy, σxy, pressure, maximum shear on the solution's mesh, and the principal
    directions; constant components (relative to the stress's own size) stated as values."""
    if scene.result.solution is None:
        return None
    mesh = scene.sample_mesh
    where = (f"mesh, {len(mesh.points) // ((mesh.order + 1) * (mesh.order + 2) // 2)} curved "
             f"order-{mesh.order} elements" if mesh.order > 1 else "grid")
    painter = Painter(scene, width_px, 3, f"{scene.name}: continuum stress on the solution's "
                      f"{where} (compression positive)")
    pv = painter.pv
    grid = _grid(scene, pv)
    s = np.asarray(mesh.stress, float)
    p_ = 0.5 * (s[:, 0] + s[:, 1])
    tau = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
    fields = {"sxx": s[:, 0], "syy": s[:, 1], "sxy": s[:, 2], "p": p_, "tau": tau}
    for k, v in fields.items():
        grid.point_data[k] = v
    surface = grid.extract_surface(nonlinear_subdivision=3, algorithm="dataset_surface")
    curves = pv_cells.element_edges(mesh)
    if len(curves) > 6000:          # too dense to read: only the boundary's element edges
        curves = pv_cells.boundary_edges(curves)
    ref = _stress_scale_reference(s)
    labels = {"sxx": ("σxx", "σxx", "stress"), "syy": ("σyy", "σyy", "stress"),
              "sxy": ("σxy", "σxy", "stress"),
              "p": ("p", "pressure p = (σxx + σyy)/2", "stress"),
              "tau": ("τ", "maximum shear τ", "shear")}
    for k, (label, title, group) in labels.items():
        values = surface.point_data[k]
        scale = choose_scale(values, group, scene.cmaps, signed=(k != "tau"), reference=ref)
        painter.field(surface, k, values, scale, label, title,
                      curves=curves if k == "p" else None)
    crosses = principal_crosses(scene)
    painter.glyphs(surface, "principal stresses: black compression, blue tension",
                   lambda p: _add_crosses(p, pv, crosses))
    painter.panels[-1]["crosses"] = len(crosses[0])
    return painter.figure()


def principal_crosses(scene, across: int = 18):
    """Segments of the principal stresses on a coarse grid: arms along the directions, length
    ∝ |σ_i| (to the 95th percentile), black for compression and blue for tension."""
    from .plot_fields import principal

    x0, y0, x1, y1 = scene.domain.bbox
    h = max(x1 - x0, y1 - y0) / across
    gx, gy = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h))
    c = np.column_stack([gx.ravel(), gy.ravel()])
    c = c[scene.domain.contains(c)]
    sampler = scene.sampler.at(c)
    st = np.column_stack([sampler(scene.sample_mesh.stress[:, k]) for k in range(3)])
    ok = np.isfinite(st).all(axis=1)
    c, st = c[ok], st[ok]
    if len(c) == 0:
        return np.empty((0, 2, 2)), np.empty(0, bool)
    s1, s2, d1 = principal(st)
    d2 = np.column_stack([-d1[:, 1], d1[:, 0]])
    top = max(float(np.percentile(np.abs(np.concatenate([s1, s2])), 95)), 1e-300)
    segs, comp = [], []
    for sv, d in ((s1, d1), (s2, d2)):
        half = (0.45 * h * np.minimum(np.abs(sv) / top, 1.0))[:, None] * d
        segs.append(np.stack([c - half, c + half], axis=1))
        comp.append(sv >= 0)
    return np.concatenate(segs), np.concatenate(comp)


def _add_crosses(p, pv, crosses) -> None:
    segs, comp = crosses
    for mask, colour in ((comp, "black"), (~comp, "#0571b0")):
        if mask.any():
            p.add_mesh(_polylines(pv, segs[mask], 0.02), color=colour, line_width=2.0,
                       render=False)


def psi_figure(scene, width_px: int, discrete=None):
    """ψ less its least-squares affine part (the gauge) as a warped surface, and beside it the
    discrete ψ of the grains less its own affine part, on one colour scale and one height
    scale, so that agreement reads as the same shape."""
    if scene.result.solution is None:
        return None
    cols = 2 if discrete is not None else 1
    title = f"{scene.name}: Airy stress function ψ less its affine part (the gauge)"
    painter = Painter(scene, width_px if cols == 2 else int(width_px * 0.6), cols, title)
    pv = painter.pv
    mesh = scene.sample_mesh
    grid = _grid(scene, pv)
    grid.point_data["psi"] = np.asarray(mesh.psi, float)
    surface = grid.extract_surface(nonlinear_subdivision=3, algorithm="dataset_surface")
    pts = np.asarray(surface.points)[:, :2]
    cont, coef = pv_cells.remove_gauge(pts, np.asarray(surface.point_data["psi"]))
    sets = [("continuum", cont, coef)]
    if discrete is not None:
        polys = [q for q, h in zip(*discrete, strict=True)
                 if np.isfinite(h) and np.isfinite(q).all()]
        discrete = (polys, None)
        dpts = np.concatenate(polys)
        dvals, dcoef = pv_cells.remove_gauge(dpts[:, :2], dpts[:, 2])
        sets.append(("grains", dvals, dcoef))
    both = np.concatenate([v[np.isfinite(v)] for _, v, _ in sets])
    scale = choose_scale(both, "psi", scene.cmaps, signed=True)
    x0, y0, x1, y1 = painter.bbox
    span = max(x1 - x0, y1 - y0)
    peak = max(float(np.nanmax(np.abs(both))), 1e-300)
    factor = 0.25 * span / peak
    for medium, vals, c in sets:
        if medium == "continuum":
            shape = surface.copy()
            shape.point_data["psi_g"] = vals
            shape.points[:, 2] = factor * vals
        else:
            shape = _facets(pv, discrete[0], vals, factor)
        title = f"{medium}: ψ − ({plane_text(c, painter.bbox, vals)})"
        _warped_panel(painter, shape, vals, scale, title, medium)
    fig = painter.figure()
    return fig


def plane_text(coef, bbox, rest) -> str:
    """a + b x + c y as a person writes it; a term below 1e-9 of the rest's range over the
    domain is round-off and left out."""
    x0, y0, x1, y1 = bbox
    size = float(np.nanmax(rest) - np.nanmin(rest)) if np.isfinite(rest).any() else 0.0
    span = max(x1 - x0, y1 - y0)
    terms = []
    for value, var in zip(coef, ("", " x", " y"), strict=True):
        if abs(value) * (span if var else 1.0) <= 1e-9 * max(size, 1e-300):
            continue
        text = format_value(abs(value)) + var
        terms.append((" − " if value < 0 else " + ") + text if terms else
                     ("−" if value < 0 else "") + text)
    return "".join(terms) or "0"


def _facets(pv, polys, vals, factor):
    """The loops' planar facets (points r^ℓ + t^c_ℓ at height ψ, less the gauge)."""
    lens = np.array([len(q) for q in polys])
    pts = np.concatenate(polys)[:, :2]
    pts = np.column_stack([pts, factor * vals])
    shape = pv.PolyData(pts, faces=pv_cells.flat_cells(lens))
    shape.point_data["psi_g"] = vals
    return shape


def _warped_panel(painter, shape, vals, scale, title, medium) -> None:
    p = painter.cv.start(painter.pw, painter.ph)
    p.add_mesh(shape, scalars="psi_g", cmap=_lut(scale, painter.pv), show_scalar_bar=False,
               clim=(scale.vmin, scale.vmax), smooth_shading=True, render=False,
               **clip_colours(scale))
    colour_bar(p, painter.cv.font, scale_ticks(scale), scale, BAR_PX / painter.ph)
    painter.text(p, title, "upper_edge", 10)
    clip = describe_clip(scale)
    if clip:
        painter.text(p, clip, (int(painter.pw * 0.06), 4), 8)
    if painter.view is None:          # the first panel's view serves the others
        p.view_vector((-1.0, -1.6, 1.3), viewup=(0, 0, 1), render=False)
        p.reset_camera(render=False)
        p.camera.zoom(1.3)
        painter.view = p.camera_position
    else:
        p.camera_position = painter.view
    painter.images.append(painter.cv.image())
    painter.panels.append({"title": title, "medium": medium, "range": (scale.vmin, scale.vmax),
                           "values": (float(np.nanmin(vals)), float(np.nanmax(vals)))})
