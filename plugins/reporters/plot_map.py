"""Field maps for the png figures (matplotlib, Agg canvas, no display).

A field is drawn as an image on a pixel raster over the domain's bounding box: pixels outside
Ω are left white, pixels inside Ω without a finite value (an undefined quantity) are painted
in :data:`INVALID_COLOUR` and named in a legend. Each map has x and y axes in the case's units,
the domain's outline with its loaded parts drawn thick, and its colour bar in an axis of its
own beside the map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .plot_scale import Scale, constant_text, describe_clip, scale_ticks

INVALID_COLOUR = "#c8c8c8"
LOADED_COLOUR = "#222222"


@dataclass
class Raster:
    """Pixel centres over the bounding box; ``inside`` marks those in Ω."""

    xs: np.ndarray
    ys: np.ndarray
    inside: np.ndarray          # (ny, nx) bool

    @property
    def extent(self) -> tuple[float, float, float, float]:
        dx, dy = self.xs[1] - self.xs[0], self.ys[1] - self.ys[0]
        return (self.xs[0] - dx / 2, self.xs[-1] + dx / 2, self.ys[0] - dy / 2,
                self.ys[-1] + dy / 2)

    @property
    def points(self) -> np.ndarray:
        """Centres of the pixels inside Ω, (M, 2), row by row."""
        X, Y = np.meshgrid(self.xs, self.ys)
        return np.column_stack([X[self.inside], Y[self.inside]])

    def image(self, values: np.ndarray) -> np.ndarray:
        """Values at :attr:`points` placed on the raster (NaN outside Ω)."""
        img = np.full(self.inside.shape, np.nan)
        img[self.inside] = values
        return img


def raster_for(domain, pixels: int) -> Raster:
    """A raster with ``pixels`` across the longer side of the domain's bounding box."""
    x0, y0, x1, y1 = domain.bbox
    h = max(x1 - x0, y1 - y0) / pixels
    nx, ny = max(int(round((x1 - x0) / h)), 8), max(int(round((y1 - y0) / h)), 8)
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    X, Y = np.meshgrid(xs, ys)
    inside = domain.contains(np.column_stack([X.ravel(), Y.ravel()])).reshape(ny, nx)
    return Raster(xs, ys, inside)


def _triangles(cells) -> np.ndarray:
    tris = []
    for kind, conn in cells:
        conn = np.asarray(conn)
        if kind == "triangle":
            tris.append(conn)
        elif kind == "quad":
            tris += [conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]]
    return np.concatenate(tris)


class MeshSampler:
    """Interpolation of nodal values of a solution's sample mesh at given points, with the
    weights found once so that every field is a weighted gather (evaluating a high-order
    solution pointwise would cost seconds). Nodes on a tensor grid (finite differences) are
    interpolated bilinearly by index arithmetic; other meshes linearly on their triangles.
    Points outside the mesh get NaN."""

    def __init__(self, nodes: np.ndarray, cells, points: np.ndarray):
        self.nodes, self.cells = nodes, cells
        xs, ys = np.unique(nodes[:, 0]), np.unique(nodes[:, 1])
        if len(xs) * len(ys) == len(nodes) and len(xs) > 1 and len(ys) > 1:
            self._verts, self._weights, self._outside = self._grid(nodes, xs, ys, points)
        else:
            self._verts, self._weights, self._outside = self._mesh(nodes, cells, points)

    @staticmethod
    def _grid(nodes, xs, ys, points):
        index = np.empty((len(xs), len(ys)), dtype=np.int64)
        index[np.searchsorted(xs, nodes[:, 0]), np.searchsorted(ys, nodes[:, 1])] = \
            np.arange(len(nodes))
        i = np.clip(np.searchsorted(xs, points[:, 0]) - 1, 0, len(xs) - 2)
        j = np.clip(np.searchsorted(ys, points[:, 1]) - 1, 0, len(ys) - 2)
        tx = (points[:, 0] - xs[i]) / (xs[i + 1] - xs[i])
        ty = (points[:, 1] - ys[j]) / (ys[j + 1] - ys[j])
        outside = (tx < -1e-9) | (tx > 1 + 1e-9) | (ty < -1e-9) | (ty > 1 + 1e-9)
        verts = np.stack([index[i, j], index[i + 1, j], index[i, j + 1], index[i + 1, j + 1]], 1)
        w = np.stack([(1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty], 1)
        return verts, w, outside

    @staticmethod
    def _mesh(nodes, cells, points):
        from matplotlib.tri import Triangulation

        tris = _triangles(cells)
        # a high-order solution's sample mesh repeats the nodes on shared element edges (σ
        # differs across them); matplotlib's trifinder needs each point once, so it runs on
        # the merged nodes, and the triangle it finds is read back with the original ones
        span = float(np.ptp(nodes, axis=0).max()) or 1.0
        _, first, merged = np.unique(np.round((nodes - nodes.min(0)) / span, 10), axis=0,
                                     return_index=True, return_inverse=True)
        unique = nodes[first]
        found = Triangulation(unique[:, 0], unique[:, 1], merged.ravel()[tris]).get_trifinder()(
            points[:, 0], points[:, 1])
        outside = found < 0
        verts = tris[np.where(outside, 0, found)]
        a, b, c = (nodes[verts[:, k]] for k in range(3))
        det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        d = points - a
        wb = (d[:, 0] * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * d[:, 1]) / det
        wc = ((b[:, 0] - a[:, 0]) * d[:, 1] - d[:, 0] * (b[:, 1] - a[:, 1])) / det
        return verts, np.stack([1 - wb - wc, wb, wc], 1), outside

    def at(self, points: np.ndarray) -> MeshSampler:
        """A sampler of the same mesh at other points."""
        return MeshSampler(self.nodes, self.cells, points)

    def __call__(self, nodal: np.ndarray) -> np.ndarray:
        v = (np.asarray(nodal, dtype=float)[self._verts] * self._weights).sum(axis=1)
        v[self._outside] = np.nan
        return v


def _norm(scale: Scale):
    from matplotlib.colors import Normalize, TwoSlopeNorm

    if scale.centred:
        return TwoSlopeNorm(vcenter=0.0, vmin=scale.vmin, vmax=scale.vmax)
    return Normalize(vmin=scale.vmin, vmax=scale.vmax)


def draw_outline(ax, domain, loaded: set[str] = frozenset()) -> None:
    """The domain's boundary, loaded parts thick (so the loaded sides can be read off)."""
    for piece in domain.pieces:
        pts = piece.point(np.linspace(0.0, 1.0, 64))
        thick = piece.part in loaded
        ax.plot(pts[:, 0], pts[:, 1], color=LOADED_COLOUR if thick else "#555555",
                lw=2.6 if thick else 0.8, solid_capstyle="butt", zorder=4)


def colour_axis(fig, ax):
    """An axis for the colour bar, beside ``ax`` (never over the field)."""
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    return make_axes_locatable(ax).append_axes("right", size="4%", pad=0.1)


def draw_map(fig, ax, raster: Raster, image: np.ndarray, scale: Scale, label: str,
             title: str, domain=None, loaded: set[str] = frozenset()):
    """One field map with its colour bar beside it; returns the image artist."""
    import matplotlib as mpl

    cmap = mpl.colormaps[scale.cmap].with_extremes(bad=(1, 1, 1, 0))
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_aspect("equal")
    cax = colour_axis(fig, ax)
    shown = image
    if scale.constant is not None or scale.empty:
        fill = np.where(raster.inside & np.isfinite(image), 1.0, np.nan)
        im = ax.imshow(fill, origin="lower", extent=raster.extent, cmap="Greys", vmin=0,
                       vmax=8, interpolation="nearest")
        text = constant_text(label, scale)
        ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes,
                fontsize=10, bbox={"facecolor": "white", "edgecolor": "#888888", "alpha": 0.9})
        cax.axis("off")
        im.stressgeo_text = text
    else:
        if scale.extend != "neither":      # clipped values (infinite ones too) take the end
            shown = np.where(raster.inside & ~np.isnan(image),
                             np.clip(image, scale.vmin, scale.vmax), np.nan)
        im = ax.imshow(np.ma.masked_invalid(shown), origin="lower", extent=raster.extent,
                       cmap=cmap, norm=_norm(scale), interpolation="bilinear")
        bar = fig.colorbar(im, cax=cax, extend=scale.extend)
        bar.set_label(label, labelpad=2)
        if scale.centred:               # both slopes of a two-slope bar ticked
            bar.set_ticks(scale_ticks(scale))
        bar.ax.tick_params(labelsize=8)
        clip = describe_clip(scale)
        if clip:                        # the title says what the arrow hides
            ax.set_title(f"{title}\n{clip}", fontsize=9)
        im.stressgeo_clip = clip
    invalid = raster.inside & ~np.isfinite(shown)
    if invalid.any():
        from matplotlib.patches import Patch

        overlay = np.where(invalid, 1.0, np.nan)
        ax.imshow(np.ma.masked_invalid(overlay), origin="lower", extent=raster.extent,
                  cmap=mpl.colors.ListedColormap([INVALID_COLOUR]), interpolation="nearest")
        ax.legend(handles=[Patch(color=INVALID_COLOUR, label="undefined (NaN)")],
                  loc="upper right", fontsize=7, framealpha=0.9)
    if domain is not None:
        draw_outline(ax, domain, loaded)
    x0, x1, y0, y1 = raster.extent
    pad = 0.02 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    return im


def new_figure(panels: int, cols: int, aspect: float, width_in: float, title: str):
    """A figure of ``panels`` map axes in ``cols`` columns sized for a domain of height/width
    ``aspect``; returns the figure and its axes (unused ones removed)."""
    from matplotlib.figure import Figure

    rows = (panels + cols - 1) // cols
    aspect = min(max(aspect, 0.2), 2.0)
    map_w = width_in * 0.86 / cols * 0.78           # the map itself: less colour bar and gaps
    panel_h = map_w * aspect + 1.05                 # plus title, tick labels and x label
    height = rows * panel_h + 0.75
    fig = Figure(figsize=(width_in, height))
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax in axes[panels:]:
        ax.remove()
    fig.suptitle(title, fontsize=12)
    fig.subplots_adjust(left=0.07, right=0.92, bottom=0.7 / height, top=1 - 0.7 / height,
                        wspace=0.3, hspace=1.0 / (map_w * aspect))
    return fig, list(axes[:panels])
