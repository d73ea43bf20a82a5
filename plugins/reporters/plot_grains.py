"""Grain-scale figures: the contact network and its loops, the discrete ψ surface, and the
comparison of the continuum stress with the coarse-grained grain stress."""

from __future__ import annotations

import numpy as np

from workbench.plugin.capabilities import GrainFabric

from .plot_map import draw_map, draw_outline, new_figure, raster_for
from .plot_scale import DEFAULT_CMAPS, choose_scale

RATTLER_COLOUR = "#bdbdbd"
WALL_COLOUR = "#4d4d4d"


def _network(result):
    return result.fabric.network if isinstance(result.fabric, GrainFabric) else None


def _loop_order(net) -> np.ndarray:
    """Entries of the loop CSR sorted loop by loop by the angle of t^c_ℓ, so that each loop's
    contact points run around it (the CSR lists a loop's contacts in no particular order)."""
    owner = np.repeat(np.arange(net.N_L), net.loop_z)
    angle = np.arctan2(net.loop_t[:, 1], net.loop_t[:, 0])
    return np.lexsort((angle, owner))


def _loop_polygons(net, heights: np.ndarray | None = None) -> list[np.ndarray]:
    """Each loop's polygon through its contact points (r^ℓ + t^c_ℓ, unwrapped), with a third
    column of per-entry ``heights`` when given."""
    order = _loop_order(net)
    owner = np.repeat(np.arange(net.N_L), net.loop_z)
    pts = (net.loop_centers[owner] + net.loop_t)[order]
    if heights is not None:
        pts = np.column_stack([pts, heights[order]])
    return np.split(pts, net.loop_ptr[1:-1])


def _contact_forces(result):
    """|f| per contact of the network, from the solved grain forces or the packing's own."""
    net = _network(result)
    sol = result.forces
    if sol is None and net.packing.forces is not None:
        from workbench.grains.forces import forces_from_file

        sol = forces_from_file(net)
    return None if sol is None else np.hypot(*sol.forces.T)


def network_figure(result, width_in: float = 11.0, cmaps: dict | None = None):
    """Loops filled by their number of contacts, force-bearing contacts as branch lines
    (coloured by |f| when forces are known), rattlers grey, walls and the domain drawn."""
    net = _network(result)
    if net is None:
        return None
    import matplotlib as mpl
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Polygon

    packing = net.packing
    c = packing.centers
    x0, y0 = c.min(axis=0)
    x1, y1 = c.max(axis=0)
    from matplotlib.figure import Figure

    aspect = min(max((y1 - y0) / max(x1 - x0, 1e-300), 0.25), 2.0)
    fig = Figure(figsize=(width_in, width_in * 0.7 * aspect + 1.0))
    ax = fig.add_axes((0.07, 0.8 / (width_in * 0.7 * aspect + 1.0), 0.7,
                       1 - 1.35 / (width_in * 0.7 * aspect + 1.0)))
    fig.suptitle(f"{result.case.name}: contact network ({net.N_RG} force-bearing grains, "
                 f"{net.N_C} contacts, {net.N_L} loops)", fontsize=12)
    ax.set_aspect("equal")
    lw = float(np.clip(40.0 / np.sqrt(max(net.N_C, 1)), 0.25, 1.5))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    sizes = net.loop_z.astype(int)
    zs = np.unique(sizes)                  # every size present gets a colour and a legend line
    cmap = mpl.colormaps[(cmaps or {}).get("loops", DEFAULT_CMAPS["loops"][0])]
    cmap = cmap.resampled(max(len(zs), 2))
    shade = np.searchsorted(zs, sizes)
    loops = PatchCollection([Polygon(p, closed=True) for p in _loop_polygons(net)],
                            facecolors=cmap(shade), edgecolors="none", alpha=0.7, zorder=1)
    ax.add_collection(loops)
    start = c[net.pairs[:, 0]]
    segs = np.stack([start, start + net.branch], axis=1)   # minimum image: no box crossing
    forces = _contact_forces(result)
    if forces is not None:
        # force chains: line width ∝ |f| (up to its 99th percentile)
        top = float(np.percentile(forces, 99)) or 1.0
        widths = 0.15 + 3.5 * lw * np.minimum(forces / top, 1.0)
        ax.add_collection(LineCollection(segs, colors="black", linewidths=widths, zorder=3))
    else:
        ax.add_collection(LineCollection(segs, colors="black", linewidths=lw, zorder=3))
    rattlers = ~net.active
    if packing.radii is not None:
        r = packing.radii
        ax.add_collection(PatchCollection([Circle(p, q) for p, q in zip(c[rattlers],
                                                                         r[rattlers],
                                                                         strict=True)],
                                          facecolors=RATTLER_COLOUR, edgecolors="none",
                                          zorder=2))
    else:
        ax.scatter(*c[rattlers].T, s=6, color=RATTLER_COLOUR, zorder=2)
    for k, wall in enumerate(packing.walls):
        if wall.profiled and packing.contact_points is not None:   # not a line: its contacts
            at = packing.contact_points[packing.contacts[:, 1] == -1 - k]
            ax.plot(at[:, 0], at[:, 1], "s", ms=3, color=WALL_COLOUR, zorder=4)
        elif not wall.profiled:
            _draw_wall(ax, wall, (x0, y0, x1, y1))
    if result.domain is not None:
        draw_outline(ax, result.domain)
    handles = [Line2D([], [], color=cmap(k), lw=6, alpha=0.7,
                      label=f"{z}-contact loops ({int((sizes == z).sum())})")
               for k, z in enumerate(zs)]
    if forces is not None:
        handles.append(Line2D([], [], color="black", lw=3.5 * lw,
                              label=f"contact, |f| ≥ {top:.3g} (width ∝ |f|)"))
    handles.append(Line2D([], [], marker="o", ls="", color=RATTLER_COLOUR,
                          label=f"rattlers ({int(rattlers.sum())})"))
    if packing.walls:
        handles.append(Line2D([], [], color=WALL_COLOUR, lw=3, label="walls"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    return fig


def _draw_wall(ax, wall, bbox) -> None:
    """A wall as the part of its line that crosses the packing's bounding box."""
    x0, y0, x1, y1 = bbox
    p, n = np.asarray(wall.point, float), np.asarray(wall.normal, float)
    t = np.array([-n[1], n[0]])
    span = 0.55 * np.hypot(x1 - x0, y1 - y0)
    mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    centre = p + t * np.dot(mid - p, t)
    ends = np.stack([centre - span * t, centre + span * t])
    ax.plot(ends[:, 0], ends[:, 1], color=WALL_COLOUR, lw=3, zorder=4)


def discrete_psi(result):
    """Facets of the discrete Airy function (theory.md §9): each system loop's polygon with ψ
    at its contact points; None without a grain-scale force solution."""
    if result.forces is None:
        return None
    from workbench.grains.potentials import loop_potentials

    pot = loop_potentials(result.forces)
    net = result.forces.network
    polys = _loop_polygons(net, pot.psi)
    owner = np.repeat(np.arange(net.N_L), net.loop_z)
    mean = np.bincount(owner, np.nan_to_num(pot.psi), net.N_L) / net.loop_z
    return polys, np.where(pot.loops, mean, np.nan)


def comparison_figure(scene):
    """Continuum and coarse-grained grain stress side by side, with their difference, for
    each component, on the comparison's own kernel."""
    r = scene.result
    if r.forces is None or r.solution is None or not isinstance(r.fabric, GrainFabric) \
            or "comparison" not in r.extra:
        return None
    kernel = r.fabric.kernel
    from workbench.grains.cg_stress import cg_stress

    # the coarse-grained stress is smooth on the kernel width: 2.5 pixels per width show it
    # (its kernel sums cost per point)
    x0, y0, x1, y1 = scene.domain.bbox
    n = int(max(24, np.ceil(2.5 * max(x1 - x0, y1 - y0) / kernel.width)))
    raster = scene.fabric_raster if n >= len(scene.fabric_raster.xs) else \
        raster_for(scene.domain, n)
    cont = scene.stress_on(raster)
    disc = np.full_like(cont, np.nan)
    ok = np.isfinite(cont).all(axis=1)
    disc[ok] = cg_stress(r.forces, kernel, raster.points[ok])
    rel = r.extra["comparison"].get("sigma_l2_rel")
    title = f"{r.case.name}: continuum against coarse-grained grain stress"
    if rel is not None:
        title += f" (relative L2 {rel:.3g})"
    fig, axes = new_figure(9, 3, scene.aspect, scene.width_in * 1.3, title)
    names = {0: r"$\sigma_{xx}$", 1: r"$\sigma_{yy}$", 2: r"$\sigma_{xy}$"}
    for k in range(3):
        both = np.concatenate([cont[:, k], disc[:, k]])
        scale = choose_scale(both, "stress", scene.cmaps)
        for col, (vals, what) in enumerate(((cont[:, k], "continuum"),
                                            (disc[:, k], "coarse-grained grains"))):
            draw_map(fig, axes[3 * k + col], raster, raster.image(vals), scale,
                     names[k], f"{names[k]}, {what}", scene.domain, scene.loaded)
        scene.map(fig, axes[3 * k + 2], cont[:, k] - disc[:, k], "difference",
                  r"$\Delta$" + names[k], f"{names[k]}: continuum − grains", raster=raster)
    return fig
