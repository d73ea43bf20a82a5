"""The numbers each figure draws: a field whose range is round-off is stated as one value, a
clipped range is marked and counted, both slopes of a diverging bar are ticked, ψ is drawn
less its affine gauge, every line of a chart is named; and the pyvista pieces: VTK's Lagrange
node order, curved element edges on the real boundary, the packing's arrays."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import ROOT, read_case

pytestmark = pytest.mark.requires("matplotlib")


# ------------------------------------------------------------------ scales (plain numbers)
def test_round_off_about_zero_is_stated_as_zero():
    """verdict-stripes' k* L/2π (≤ 5.8e-14 against one wavelength across Ω) is zero."""
    from stressgeo_plugins.reporters.plot_scale import choose_scale, constant_text

    rng = np.random.default_rng(1)
    k = np.abs(rng.normal(scale=2e-14, size=500))
    s = choose_scale(k, "wavenumber", signed=False, reference=1.0)
    assert s.constant == 0.0 and s.spread == pytest.approx(k.max())
    text = constant_text("k*", s)
    assert text.startswith("k* = 0 everywhere") and f"{k.max():.3e}" in text
    # a real wavenumber field of the same shape is drawn
    assert choose_scale(k * 1e13, "wavenumber", signed=False, reference=1.0).constant is None


def test_a_constant_pressure_with_mesh_noise_is_stated_as_its_value():
    """annulus-pressure's Lamé pressure −0.0667 with noise at 1e-5 is one value; a field
    varying by 1 % of its size is still drawn."""
    from stressgeo_plugins.reporters.plot_scale import CONSTANT_FRACTION, choose_scale

    rng = np.random.default_rng(2)
    p = -1.0 / 15.0 + 1e-5 * rng.standard_normal(2000)
    s = choose_scale(p, "stress", reference=1.13)
    assert s.constant == pytest.approx(-1.0 / 15.0, abs=1e-6)
    assert s.spread == pytest.approx(np.ptp(p)) and s.spread < CONSTANT_FRACTION * 1.13
    varying = -1.0 / 15.0 * (1 + 0.01 * np.linspace(-1, 1, 500))
    assert choose_scale(varying, "stress").constant is None


def test_a_capped_scale_is_marked_and_counts_what_it_hides():
    """The mobilised-friction map: its scale reaches the largest finite value (2.71 is shown,
    not stopped at 2), and infinities (tensile mean stress) are clipped and counted."""
    from stressgeo_plugins.reporters.plot_fields import mobilised_cap
    from stressgeo_plugins.reporters.plot_scale import choose_scale, describe_clip

    mob = np.linspace(1.6, 2.71, 1000)
    s = choose_scale(mob, "mobilised", signed=False, cap=mobilised_cap(mob))
    assert s.vmax == pytest.approx(2.71) and not s.clipped
    mob = np.concatenate([mob, np.full(100, np.inf)])
    s = choose_scale(mob, "mobilised", signed=False, cap=mobilised_cap(mob))
    assert s.extend == "max" and s.vmax == pytest.approx(2.71)
    assert s.above == pytest.approx(100 / 1100)
    assert describe_clip(s).startswith("clipped: 9.1% above 2.71")


def test_both_slopes_of_a_two_slope_bar_are_ticked():
    from stressgeo_plugins.reporters.plot_scale import choose_scale, scale_ticks

    for lo, hi in ((-0.05, 1.0), (-1.0, 0.3), (-0.5, 0.5)):
        s = choose_scale(np.linspace(lo, hi, 400), "stress")
        assert s.centred
        ticks = scale_ticks(s)
        assert min(ticks) == pytest.approx(lo) and max(ticks) == pytest.approx(hi)
        assert any(t < 0 for t in ticks) and any(t > 0 for t in ticks)


def test_matplotlib_maps_state_values_and_tick_both_sides():
    """draw_map on a constant field writes the value; on a two-slope field its colour bar has
    ticks below and above zero; a clipped field says so in its title."""
    from matplotlib.figure import Figure
    from stressgeo_plugins.reporters.plot_map import draw_map, raster_for
    from stressgeo_plugins.reporters.plot_scale import choose_scale

    from workbench.geometry.domain import rectangle

    raster = raster_for(rectangle([0, 0, 2, 1]), 40)
    x = raster.points[:, 0]
    fig = Figure()
    ax = fig.add_subplot()
    im = draw_map(fig, ax, raster, raster.image(np.full(len(x), 0.25) + 1e-9 * x),
                  choose_scale(np.full(len(x), 0.25) + 1e-9 * x), "p", "p")
    assert im.stressgeo_text.startswith("p = 0.25 everywhere")
    assert any("0.25 everywhere" in t.get_text() for t in ax.texts)
    fig = Figure()
    ax = fig.add_subplot()
    v = x - 0.1                                      # −0.1 … 1.9: a short negative side
    draw_map(fig, ax, raster, raster.image(v), choose_scale(v, "stress"), "σ", "σ")
    ticks = fig.axes[-1].get_yticks()
    assert (ticks < 0).any() and (ticks > 0).any()
    spike = x.copy()
    spike[np.argmax(x)] = 500.0                      # a point load's patch: one pixel
    fig = Figure()
    ax = fig.add_subplot()
    im = draw_map(fig, ax, raster, raster.image(spike), choose_scale(spike, "stress"), "σ", "σ")
    assert im.stressgeo_clip.startswith("clipped:") and "clipped:" in ax.get_title()


# ------------------------------------------------------------------ ψ gauge, charts
def test_affine_gauge_is_removed_exactly():
    from stressgeo_plugins.reporters.pv_cells import remove_gauge

    rng = np.random.default_rng(4)
    p = rng.uniform(-1, 2, size=(300, 2))
    bump = np.cos(p[:, 0]) * p[:, 1] ** 2
    rest, coef = remove_gauge(p, 7.0 - 3.0 * p[:, 0] + 250.0 * p[:, 1] + bump)
    rest0, coef0 = remove_gauge(p, bump)
    assert rest == pytest.approx(rest0, abs=1e-9)
    assert coef - coef0 == pytest.approx([7.0, -3.0, 250.0])
    flat, _ = remove_gauge(p, 1.0 + 2.0 * p[:, 0] - p[:, 1])
    assert np.abs(flat).max() < 1e-12


def test_point_load_figure_draws_the_tests_numbers():
    from stressgeo_plugins.reporters.plot_behaviour import point_load_figure

    rows = [{"z": z, "peaks": 2, "offsets": [-0.5 * z, 0.5 * z], "widths": [0.2 * z, 0.2 * z],
             "heights": [1.0 / z, 1.0 / z]} for z in (1.0, 2.0, 4.0)]
    tests = [{"test": "point_load", "medium": m, "indicates": "hyperbolic", "label": "rays",
              "numbers": {"depths": rows, "width": 0.3, "tracks": [],
                          "width_fit": {"beta": 1.0, "w0": 0.0, "c": 0.2}}}
             for m in ("continuum", "grains")]
    assert point_load_figure({"classification": {}}, "x") is None
    fig = point_load_figure({"classification": {"behaviour": {"tests": tests}}}, "x")
    assert [d["medium"] for d in fig.stressgeo_drawn] == ["continuum", "grains"]
    assert fig.stressgeo_drawn[0]["peaks"] == 6
    fit = fig.axes[1].lines[1].get_ydata()          # w = c z with β = 1
    assert fit == pytest.approx([0.2, 0.4, 0.8])
    assert fig.axes[1].lines[0].get_ydata() == pytest.approx([0.2, 0.4, 0.8])


def test_sweep_plot_names_every_line():
    """A sweep plot with 13 combinations of the other axes names all 13 in its legend."""
    pd = pytest.importorskip("pandas")
    from types import SimpleNamespace

    from matplotlib.figure import Figure

    from workbench.study.summary import draw_lines

    rows = [{"case": f"c{a}-{b}", "a": float(a), "b": b, "value": a * b, "status": "ok"}
            for a in range(3) for b in range(13)]
    sweep = SimpleNamespace(axes={"a": [0, 1, 2], "b": list(range(13))}, name="s")
    ax = Figure().add_subplot()
    labels = draw_lines(ax, sweep, pd.DataFrame(rows), "a", "value")
    assert len(set(labels)) == 13 == len(ax.lines)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == labels
    assert len({tuple(line.get_color()) for line in ax.lines}) == 13


def test_integer_sweep_values_name_folders_as_integers():
    from workbench.study.sweep import _slug

    assert _slug({"packing.seed": 1}) == "seed-1"
    assert _slug({"fabric.M": 2.5, "packing.seed": 3}) == "M-2.5_seed-3"


# ------------------------------------------------------------------ pyvista pieces
@pytest.mark.requires("vtk")
def test_lagrange_node_order_is_vtks():
    """Our node order of an order-n triangle is VTK's own (vtkLagrangeTriangle's parametric
    coordinates), n = 2…6."""
    import vtkmodules.vtkCommonDataModel as dm
    from stressgeo_plugins.reporters.pv_cells import vtk_triangle_order

    for n in range(2, 7):
        cell = dm.vtkLagrangeTriangle()
        npts = (n + 1) * (n + 2) // 2
        cell.GetPointIds().SetNumberOfIds(npts)
        cell.GetPoints().SetNumberOfPoints(npts)
        cell.Initialize()
        pc = np.array(cell.GetParametricCoords()[: 3 * npts]).reshape(-1, 3)[:, :2]
        assert np.abs(pc - np.array(vtk_triangle_order(n)) / n).max() < 1e-12


@pytest.mark.requires("mfem", "gmsh")
def test_mfem_cells_have_curved_edges_on_the_real_boundary():
    """The annulus's element edges drawn from the Lagrange nodes lie on its circles, where the
    chords between their ends miss by about h²/8r."""
    from stressgeo_plugins.reporters.pv_cells import boundary_edges, element_edges

    from workbench import load_case, run_case

    res = run_case(load_case(read_case("annulus-pressure.toml") | {
        "solver": {"backend": "mfem", "h": 0.35, "order": 3},
        "output": {"formats": ["json"]}}, base_dir=ROOT / "cases"), write=False)
    assert res.ok, res.error
    mesh = res.solution.sample_mesh()
    assert mesh.order == 3
    curves = boundary_edges(element_edges(mesh, samples=9))
    r = np.hypot(curves[..., 0], curves[..., 1])
    radii = np.unique(np.round(r[:, 0], 6))
    assert len(radii) == 2
    on = np.abs(r - np.where(r[:, :1] < radii.mean(), radii[0], radii[1])).max()
    chord = 0.5 * (curves[:, 0] + curves[:, -1])
    miss = np.abs(np.hypot(chord[:, 0], chord[:, 1]) - r[:, 0]).max()
    assert on < 0.05 * miss, (on, miss)


def test_pyvista_and_vtk_load_only_when_pictures_are_asked_for(tmp_path):
    """A json run imports neither pyvista nor VTK nor matplotlib (nor chooses a window)."""
    import os
    import subprocess
    import sys

    code = ("import sys; from workbench import load_case, run_case; "
            "from tests.conftest import read_case; "
            "r = run_case(load_case(read_case('uniform-compression.toml')), write=False); "
            "assert r.ok; print(sorted(m for m in ('pyvista', 'vtkmodules', 'matplotlib') "
            "if m in sys.modules), repr(__import__('os').environ.get("
            "'VTK_DEFAULT_OPENGL_WINDOW')))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["[]", "None"]


@pytest.mark.requires("pyvista")
def test_pyvista_stress_figure_states_a_uniform_stress_as_values(tmp_path):
    """Uniform compression (σ = (1, 2, 0.3) exactly): every stress panel pyvista draws states
    its value, no colour bar; the image is the figure's width; ψ less its gauge is a
    quadratic with its plane removed."""
    from stressgeo_plugins.reporters import pv_figures
    from stressgeo_plugins.reporters.plot_fields import Scene

    from workbench import load_case, run_case

    res = run_case(load_case(read_case("uniform-compression.toml")), write=False)
    assert res.ok, res.error
    scene = Scene(res, pixels=60)
    fig = pv_figures.stress_figure(scene, 600)
    exact = {"σxx": 1.0, "σyy": 2.0, "σxy": 0.3, "p": 1.5, "τ": np.hypot(0.5, 0.3)}
    for panel in fig.panels[:5]:
        assert panel["constant"] == pytest.approx(exact[panel["label"]], abs=1e-6), panel
        assert panel["text"].startswith(f"{panel['label']} = ")
    assert fig.panels[5]["crosses"] > 0
    assert fig.image.shape[1] == 600 and fig.image.std() > 5
    fig.savefig(tmp_path / "stress.png")
    psi = pv_figures.psi_figure(scene, 600)
    lo, hi = psi.panels[0]["values"]
    assert lo < 0 < hi            # the quadratic less its least-squares plane changes sign


@pytest.mark.requires("pyvista")
@pytest.mark.parametrize("window", ["vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow"])
def test_each_off_screen_window_draws_quietly(window, tmp_path):
    """With the window class set (EGL, or OSMesa where EGL is missing), a pyvista figure is
    drawn in a process without DISPLAY and nothing reaches stderr."""
    import ctypes.util
    import os
    import subprocess
    import sys

    lib = {"vtkEGLRenderWindow": "EGL", "vtkOSOpenGLRenderWindow": "OSMesa"}[window]
    if ctypes.util.find_library(lib) is None:
        pytest.skip(f"lib{lib} is not installed (Debian: "
                    f"{'libegl1' if lib == 'EGL' else 'libosmesa6'})")
    code = ("import os; from workbench import load_case, run_case; "
            "from tests.conftest import read_case; "
            "from stressgeo_plugins.reporters import pv_figures; "
            "from stressgeo_plugins.reporters.plot_fields import Scene; "
            "r = run_case(load_case(read_case('uniform-compression.toml')), write=False); "
            "f = pv_figures.stress_figure(Scene(r, pixels=40), 450); "
            f"f.savefig({str(tmp_path / 'f.png')!r}); "
            "print(os.environ['VTK_DEFAULT_OPENGL_WINDOW'], f.image.std() > 5)")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(PYTHONPATH=str(ROOT), VTK_DEFAULT_OPENGL_WINDOW=window)
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stderr == ""
    assert proc.stdout.split() == [window, "True"]
