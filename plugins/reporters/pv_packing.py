"""The packing drawn with pyvista: grains as disks (one glyph filter over all centres),
force chains as tubes of radius ∝ |f| (one tube filter over all contacts), loops as polygons
filled by their number of contacts (one polygon set), rattlers grey, walls and the domain.
Every step is a whole-array filter, so 10⁵ grains cost about what 10³ do."""

from __future__ import annotations

import numpy as np

from . import pv_cells
from .plot_grains import RATTLER_COLOUR, WALL_COLOUR, _contact_forces, _network
from .pv_figures import BAR_PX, TITLE_PX, Figure, _polylines, add_text, parallel_camera

GRAIN_COLOUR = "#f2e6cf"


def loop_sizes_legend(sizes: np.ndarray) -> list[int]:
    """Every loop size present, smallest first (the legend names each)."""
    return sorted(int(z) for z in np.unique(sizes))


def network_figure(result, width_px: int, cmaps: dict | None = None):
    """The contact network: loops by size, grains as disks, force chains as tubes (radius ∝
    |f| when forces are known), rattlers grey, walls and the domain's outline."""
    net = _network(result)
    if net is None:
        return None
    import matplotlib as mpl

    from .plot_scale import DEFAULT_CMAPS
    from .pv_window import canvas

    cv = canvas()
    pv = cv.pv
    packing = net.packing
    c = np.asarray(packing.centers, float)
    x0, y0 = c.min(axis=0)
    x1, y1 = c.max(axis=0)
    pad = 0.03 * max(x1 - x0, y1 - y0)
    x0, y0, x1, y1 = x0 - pad, y0 - pad, x1 + pad, y1 + pad
    aspect = min(max((y1 - y0) / (x1 - x0), 0.25), 2.0)
    w = int(width_px)
    map_w = int(w * 0.78)
    map_h = int(map_w * aspect)
    bottom = BAR_PX + 26                   # the loop-size bar, and the key under it
    h = map_h + TITLE_PX + bottom
    p = cv.start(w, h)
    drawn: dict = {"grains": int(len(c)), "contacts": int(net.N_C), "loops": int(net.N_L)}

    # loops, filled by size (categorical: one colour per size present)
    sizes = np.asarray(net.loop_z, int)
    present = loop_sizes_legend(sizes)
    if net.N_L:
        faces, lpts = pv_cells.loop_faces(net)
        # above the disks, half transparent: the grains show through their loops
        loops = pv.PolyData(np.column_stack([lpts, np.full(len(lpts), -0.01)]), faces=faces)
        rank = np.searchsorted(present, sizes)
        loops.cell_data["loop size"] = rank.astype(float)
        cmap = mpl.colormaps[(cmaps or {}).get("loops", DEFAULT_CMAPS["loops"][0])]
        table = mpl.colors.ListedColormap(cmap(np.linspace(0, 1, max(len(present), 2)))
                                          [: len(present)])
        annotations = {float(k): f"{z}" for k, z in enumerate(present)}
        p.add_mesh(loops, scalars="loop size", cmap=table, clim=(-0.5, len(present) - 0.5),
                   opacity=0.55, lighting=False, categories=True, annotations=annotations,
                   render=False,
                   scalar_bar_args={"title": "contacts per loop", "vertical": False,
                                    "position_x": 0.2, "position_y": (bottom - 70) / h,
                                    "width": 0.6, "height": 40 / h,
                                    "color": "black", "n_labels": 0, "label_font_size": 11,
                                    "title_font_size": 12, "font_family": "arial"})
    drawn["loop_sizes"] = present

    # grains as disks: force-bearing in one colour, rattlers grey
    radii = packing.radii if packing.radii is not None else \
        np.full(len(c), 0.15 * np.median(np.linalg.norm(net.branch, axis=1)))
    rattlers = ~np.asarray(net.active, bool)
    # fewer facets per disk and tube side for big packings (each is a few pixels wide)
    big = len(c) > 20_000
    disk = pv.Disc(inner=0.0, outer=1.0, r_res=1, c_res=10 if big else 18)
    for mask, colour in ((~rattlers, GRAIN_COLOUR), (rattlers, RATTLER_COLOUR)):
        if mask.any():
            centres = pv.PolyData(np.column_stack([c[mask], np.full(mask.sum(), -0.02)]))
            centres.point_data["radius"] = np.asarray(radii, float)[mask]
            p.add_mesh(centres.glyph(geom=disk, scale="radius", orient=False),
                       color=colour, lighting=False, render=False)
    drawn["rattlers"] = int(rattlers.sum())

    # force chains: tubes of radius ∝ |f| (to its 99th percentile), or thin lines
    segs = pv_cells.chain_segments(net)
    forces = _contact_forces(result)
    r0 = 0.12 * float(np.median(radii))
    tubes = _polylines(pv, segs, 0.0)
    if forces is not None:
        top = float(np.percentile(forces, 99)) or 1.0
        share = np.minimum(np.asarray(forces) / top, 1.0)
        tubes.point_data["f"] = np.repeat(share, 2)
        chains = tubes.tube(radius=r0 * 0.2, scalars="f", radius_factor=12.0,
                            n_sides=4 if big else 6, capping=False)
        drawn["force_top"] = top
    else:
        chains = tubes.tube(radius=r0, n_sides=4 if big else 6, capping=False)
    p.add_mesh(chains, color="black", lighting=False, render=False)
    for wall in (w for w in packing.walls if not w.profiled):    # a profile is not a line
        p.add_mesh(_polylines(pv, [_wall_line(wall, (x0, y0, x1, y1))], 0.03),
                   color=WALL_COLOUR, line_width=4, render=False)
    if result.domain is not None:
        lines = [piece.point(np.linspace(0.0, 1.0, 96)) for piece in result.domain.pieces]
        p.add_mesh(_polylines(pv, lines, 0.04), color="#1f78b4", line_width=2, render=False)
    parts = [f"disks: grains (grey: {drawn['rattlers']} rattlers)"]
    parts.append(f"tubes: contacts, radius ∝ |f| up to {drawn['force_top']:.3g}"
                 if forces is not None else "tubes: contacts")
    if result.domain is not None:
        parts.append("blue: domain")
    if packing.walls:
        parts.append("dark grey: walls")
    key = "; ".join(parts)
    add_text(p, cv.font, key, (int(w * 0.04), 4), 8)
    add_text(p, cv.font, f"{result.case.name}: contact network ({net.N_RG} force-bearing "
             f"grains, {net.N_C} contacts, {net.N_L} loops)", "upper_edge", 12, (w, h))
    parallel_camera(p, (x0, y0, x1, y1), map_w, map_h, h, bottom)
    drawn["key"] = key
    return Figure(cv.image()[..., :3], [drawn])


def _wall_line(wall, bbox) -> np.ndarray:
    """The part of a wall's line across the packing's bounding box."""
    x0, y0, x1, y1 = bbox
    q, n = np.asarray(wall.point, float), np.asarray(wall.normal, float)
    t = np.array([-n[1], n[0]])
    span = 0.5 * (abs(t[0]) * (x1 - x0) + abs(t[1]) * (y1 - y0))   # to the box's sides
    mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    centre = q + t * np.dot(mid - q, t)
    return np.stack([centre - span * t, centre + span * t])
