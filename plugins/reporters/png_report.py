"""Reporter ``png``: figures for a paper, drawn off-screen.

One PNG per figure that the run has the numbers for (see :data:`FIGURES`); the others are
skipped. The fields on the solution's mesh (σ, ψ) and the packing are drawn with pyvista
(VTK off-screen: EGL, or OSMesa where EGL cannot start; :mod:`.pv_window`), the charts and the
raster maps of fabric and verdict with matplotlib's Agg canvas; ``renderer = "matplotlib"``
draws everything with matplotlib. ``[output.png]`` chooses the figures, the width in pixels,
the dpi, the raster resolution of the maps and colour maps by quantity group. Nothing here
needs a display, and the plotting libraries are imported only when pictures are written.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator

from workbench import Reporter, hookimpl
from workbench.plugin.components import Params
from workbench.services.outputs import atomic_write

from .plot_scale import DEFAULT_CMAPS

#: figure name -> what it shows (file name: <name>.png)
FIGURES = {
    "network": "contact network, loops coloured by size, rattlers grey, walls",
    "fabric": "ellipses of F over tr F (or anisotropy), and λmin/λmax",
    "psi": "ψ less its affine gauge as a warped surface, and the grains' ψ (likewise) when the "
           "force solve ran",
    "stress": "σ components, pressure, shear, principal directions, on the solution's mesh",
    "verdict": "λmin/λmax, k* L/2π with its regions, Coulomb margin",
    "probe": "point-load profiles with the fitted x_p(z) and w(z)",
    "point_load": "the point-load tests of the verdict: peaks by depth, widths and their fit",
    "saint_venant": "Saint-Venant decay curve",
    "comparison": "continuum and coarse-grained grain stress, and their difference",
    "bands": "errors by distance band from the boundary (continuum and baselines)",
}


class PNGParams(Params):
    figures: list[str] = Field(default_factory=lambda: list(FIGURES),
                               description="which figures to draw (those the run has data for)")
    width: int = Field(1400, ge=300, le=8000, description="figure width in pixels")
    dpi: int = Field(110, ge=50, le=600, description="dots per inch of the PNG files")
    pixels: int = Field(240, ge=40, le=2000,
                        description="raster points across the longer side of a map")
    cmaps: dict[str, str] = Field(default_factory=dict,
                                  description="matplotlib colour map by quantity group "
                                              f"({', '.join(DEFAULT_CMAPS)}, diverging)")
    fabric_map: Literal["trace", "anisotropy"] = Field(
        "trace", description="map under the fabric ellipses")
    renderer: Literal["pyvista", "matplotlib"] = Field(
        "pyvista", description="who draws the fields on the mesh and the packing (network, "
                               "psi, stress): pyvista (VTK, off-screen) or matplotlib")

    @field_validator("figures")
    @classmethod
    def _known_figures(cls, v: list[str]) -> list[str]:
        bad = [f for f in v if f not in FIGURES]
        if bad:
            raise ValueError(f"unknown figure(s) {', '.join(bad)}; expected some of "
                             f"{', '.join(FIGURES)}")
        return v

    @field_validator("cmaps")
    @classmethod
    def _known_cmaps(cls, v: dict[str, str]) -> dict[str, str]:
        groups = [*DEFAULT_CMAPS, "diverging"]
        bad = [g for g in v if g not in groups]
        if bad:
            raise ValueError(f"unknown quantity group(s) {', '.join(bad)}; expected some of "
                             f"{', '.join(groups)}")
        from importlib.util import find_spec

        if v and find_spec("matplotlib") is not None:
            import matplotlib as mpl

            unknown = [m for m in v.values() if m not in mpl.colormaps]
            if unknown:
                raise ValueError(f"unknown colour map(s) {', '.join(unknown)} (any matplotlib "
                                 "colour map name, e.g. viridis, RdBu_r)")
        return v


#: figures pyvista draws when it is the renderer
PYVISTA_FIGURES = {"network", "psi", "stress"}
#: figures drawn from report.json's numbers alone
FROM_REPORT = {"saint_venant", "bands", "point_load"}


def build_figures(result, params: PNGParams, only=None):
    """Yield (name, figure or None) for the selected figures, in order; None means the run has
    no numbers for that figure."""
    from .plot_behaviour import point_load_figure
    from .plot_curves import bands_figure, probe_figure, saint_venant_figure
    from .plot_fields import Scene, fabric_figure, psi_figure, stress_figure, verdict_figure
    from .plot_grains import comparison_figure, discrete_psi, network_figure

    width_in = params.width / params.dpi
    scene = Scene(result, pixels=params.pixels, width_in=width_in, cmaps=dict(params.cmaps))
    report = None
    has_domain = result.domain is not None
    pv = params.renderer == "pyvista"
    for name in only or params.figures:
        if pv and name in PYVISTA_FIGURES:
            fig = _pyvista_figure(name, result, scene, params)
        elif name == "network":
            fig = network_figure(result, width_in, params.cmaps)
        elif name in FROM_REPORT:
            report = report if report is not None else result.report()
            make = {"saint_venant": saint_venant_figure, "bands": bands_figure,
                    "point_load": point_load_figure}[name]
            fig = make(report, result.case.name, width_in * (1.0 if name == "point_load"
                                                             else 0.6))
        elif not has_domain:
            fig = None
        elif name == "fabric":
            fig = fabric_figure(scene, params.fabric_map)
        elif name == "psi":
            fig = psi_figure(scene, discrete_psi(result))
        elif name == "stress":
            fig = stress_figure(scene)
        elif name == "verdict":
            fig = verdict_figure(scene)
        elif name == "probe":
            fig = probe_figure(result, width_in)
        elif name == "comparison":
            fig = comparison_figure(scene)
        else:
            fig = None
        yield name, fig


def _pyvista_figure(name: str, result, scene, params: PNGParams):
    from .plot_grains import discrete_psi

    if name == "network":
        from .pv_packing import network_figure

        return network_figure(result, params.width, params.cmaps)
    if result.domain is None:
        return None
    from . import pv_figures

    if name == "psi":
        return pv_figures.psi_figure(scene, params.width, discrete_psi(result))
    return pv_figures.stress_figure(scene, params.width)


def save_figure(fig, path: Path, dpi: int) -> Path:
    """Write a figure as PNG (atomically) and release it."""
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png",
                                                           facecolor="white",
                                                           pil_kwargs={"compress_level": 4}))
    finally:
        fig.clear()


class PNGReporter(Reporter):
    name = "png"
    requires = {"matplotlib": "pip install 'stressgeo[images]'",
                "pyvista": "pip install 'stressgeo[images]'"}
    Params = PNGParams
    description = ("figures (network, fabric, psi, stress, verdict, probe, point_load, "
                   "saint_venant, comparison, bands) as PNG, off-screen with pyvista (fields "
                   "on the mesh, the packing) and matplotlib (charts, raster maps)")

    def write(self, result, outdir: Path, params) -> list[Path]:
        params = params if params is not None else PNGParams()
        outdir = Path(outdir)
        written, seconds = [], {}
        t0 = time.perf_counter()
        for name, fig in build_figures(result, params):
            if fig is not None:
                written.append(save_figure(fig, outdir / f"{name}.png", params.dpi))
                seconds[name] = round(time.perf_counter() - t0, 4)
            t0 = time.perf_counter()
        result.extra["figures"] = {"files": [p.name for p in written], "seconds": seconds}
        return written


@hookimpl
def stressgeo_reporters():
    return [PNGReporter]
