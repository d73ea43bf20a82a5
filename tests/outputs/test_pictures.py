"""Figures and HTML pages: every figure rendered with no display for four kinds of case (the
fields and the packing by pyvista off-screen, the charts by matplotlib), each PNG checked for
its size and content, the run's stderr checked for VTK and display lines, and the
colour-scale and glyph arithmetic checked against exact values."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT, read_case

pytestmark = pytest.mark.requires("matplotlib", "pyvista", "jinja2")

WIDTH, DPI = 900, 100
LINE_PLOTS = {"probe", "bands", "saint_venant", "point_load"}
#: figures whose fields are all constant (the point-load case's isotropic, uniform fabric):
#: stated as values on grey, so few colours
CONSTANT = {("probe", "fabric"), ("probe", "verdict")}

#: small versions of the shipped cases (the same physics, coarser, so the suite stays fast)
EXPECTED = {
    "demo": {"fabric", "psi", "stress", "verdict"},
    "packing": {"network", "fabric", "verdict"},
    "probe": {"fabric", "psi", "stress", "verdict", "probe", "point_load"},
    "discrete": {"network", "fabric", "psi", "stress", "verdict", "comparison", "bands"},
}


def picture_cases() -> dict[str, dict]:
    out = {"png": {"width": WIDTH, "dpi": DPI, "pixels": 120}}
    demo = read_case("demo.toml")
    demo["solver"]["h"] = 0.05
    packing = read_case("synthetic-graded.toml")
    packing["packing"]["size"] = [60.0, 30.0]
    packing["fabric"]["M"] = 10.0
    probe = read_case("point-load.toml")
    probe["solver"]["h"] = 0.1
    discrete = read_case("discrete-point-load.toml")
    discrete["packing"].update(size=[30.0, 16.0], patch=[5.0, 3.0])
    discrete["fabric"]["M"] = 10.0
    discrete["solver"]["h"] = 1.0
    cases = {"demo": demo, "packing": packing, "probe": probe, "discrete": discrete}
    for name, c in cases.items():
        c["case"]["name"] = name
        c["output"] = {"formats": ["json", "png", "html"], **out}
    return cases


def render_all(root: str) -> None:
    """Run the picture cases into root/<name> (called in a child process without DISPLAY)."""
    from workbench import load_case, run_case

    for name, raw in picture_cases().items():
        case = load_case(raw, base_dir=ROOT / "cases", file=f"{name}.toml")
        result = run_case(case, out=Path(root) / name)
        assert result.ok, result.error
    # what drew the fields: VTK loaded in this process, with an off-screen window class
    print("window", os.environ.get("VTK_DEFAULT_OPENGL_WINDOW"),
          "vtk-loaded", "vtkmodules.vtkRenderingOpenGL2" in sys.modules)


def _quiet_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(ROOT)
    return env


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    root = tmp_path_factory.mktemp("pictures")
    env = _quiet_env()
    # a first import may build matplotlib's font cache (one line on stderr); not a run's output
    subprocess.run([sys.executable, "-c", "import matplotlib.figure"], env=env, check=True,
                   capture_output=True)
    code = f"from tests.outputs.test_pictures import render_all; render_all({str(root)!r})"
    proc = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root, proc.stdout, proc.stderr


def test_render_is_quiet(rendered):
    _, stdout, stderr = rendered
    assert stderr == "", stderr[-2000:]
    report = stdout.lower().replace("window vtk", "window ").replace("vtk-loaded", "")
    for word in ("vtk", "x server", "display", "warn", "error", "traceback"):
        assert word not in report, stdout[-2000:]


def test_fields_were_drawn_by_pyvista_off_screen(rendered):
    """The run loaded VTK and rendered through an off-screen window class (EGL, or OSMesa)."""
    _, stdout, _ = rendered
    line = next(s for s in stdout.splitlines() if s.startswith("window "))
    _, window, _, loaded = line.split()
    assert window in ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
    assert loaded == "True"


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


@pytest.mark.parametrize("case", list(EXPECTED))
def test_every_figure_drawn_sized_and_not_blank(rendered, case):
    root, _, _ = rendered
    folder = root / case
    drawn = {p.stem for p in folder.glob("*.png")}
    assert drawn == EXPECTED[case]
    report = json.loads((folder / "report.json").read_text())
    assert set(report["figures"]["files"]) == {f"{n}.png" for n in EXPECTED[case]}
    for name in EXPECTED[case]:
        img = _pixels(folder / f"{name}.png")
        h, w, _ = img.shape
        # width = [output.png] width (psi and the line plots use a fixed fraction of it)
        assert w in (WIDTH, round(0.6 * WIDTH), round(1.3 * WIDTH)), (name, w)
        assert 200 < h < 3 * WIDTH, (name, h)
        grey = img.mean(axis=2)
        assert grey.std() > 12, f"{case}/{name} looks blank"
        colours = np.unique((img // 16).reshape(-1, 3), axis=0)
        tinted = colours[np.ptp(colours.astype(int), axis=1) > 2]
        if name in LINE_PLOTS:
            assert len(colours) >= 8 and len(tinted) >= 1, f"{case}/{name}: no curves"
        elif (case, name) not in CONSTANT:
            assert len(colours) >= 24 and len(tinted) >= 8, \
                f"{case}/{name}: only {len(colours)} colours"
        # a map must use the colour range, not sit on one colour: no colour covers 90 %
        _, counts = np.unique(img.reshape(-1, 3), axis=0, return_counts=True)
        assert counts.max() < 0.9 * h * w, f"{case}/{name}: one colour covers the figure"


# ------------------------------------------------------------------ scale and glyph arithmetic
def test_scale_constant_field_is_stated_as_a_value():
    from stressgeo_plugins.reporters.plot_scale import choose_scale

    s = choose_scale(np.full(100, 0.5))
    assert s.constant == pytest.approx(0.5)
    assert choose_scale(np.array([np.nan, np.nan])).empty


def test_scale_diverging_only_when_the_sign_changes():
    from stressgeo_plugins.reporters.plot_scale import choose_scale

    compressive = np.linspace(0.8, 1.19, 200)       # the all-compressive field of the issue
    s = choose_scale(compressive, "stress")
    assert not s.centred and s.cmap == "YlOrRd"
    assert (s.vmin, s.vmax) == pytest.approx((0.8, 1.19))
    signed = np.linspace(-0.3, 1.0, 200)
    s = choose_scale(signed, "stress")
    assert s.centred and s.cmap == "RdBu_r" and (s.vmin, s.vmax) == pytest.approx((-0.3, 1))
    sliver = np.concatenate([np.linspace(0.0, 1.0, 200), [-1e-4]])   # round-off below zero
    assert not choose_scale(sliver, "stress").centred
    assert not choose_scale(signed, "shear", signed=False).centred
    assert choose_scale(signed, "stress", {"diverging": "PiYG"}).cmap == "PiYG"


def test_scale_clips_a_point_load_spike_and_says_so():
    from stressgeo_plugins.reporters.plot_scale import choose_scale

    v = np.concatenate([np.linspace(0.0, 1.0, 1000), [50.0]])
    s = choose_scale(v, "stress")
    assert s.extend == "max" and s.vmax == pytest.approx(np.percentile(v, 99.0))
    assert choose_scale(np.linspace(0.0, 1.0, 1000)).extend == "neither"


def test_principal_stresses_match_the_eigen_decomposition():
    from stressgeo_plugins.reporters.plot_fields import principal

    rng = np.random.default_rng(3)
    s = rng.normal(size=(50, 3))
    s1, s2, d1 = principal(s)
    for k in range(len(s)):
        S = np.array([[s[k, 0], s[k, 2]], [s[k, 2], s[k, 1]]])
        w, v = np.linalg.eigh(S)
        assert (s1[k], s2[k]) == pytest.approx((w[1], w[0]))
        assert abs(abs(d1[k] @ v[:, 1]) - 1.0) < 1e-12
        assert S @ d1[k] == pytest.approx(s1[k] * d1[k])


def test_mesh_sampler_is_exact_for_a_linear_field():
    from stressgeo_plugins.reporters.plot_map import MeshSampler, raster_for

    from workbench.continuum.solution import SampleMesh
    from workbench.geometry.domain import rectangle

    xs, ys = np.meshgrid(np.linspace(0, 2, 9), np.linspace(0, 1, 5), indexing="ij")
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    idx = np.arange(len(pts)).reshape(9, 5)
    quads = np.stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(),
                      idx[:-1, 1:].ravel()], 1)
    mesh = SampleMesh(pts, [("quad", quads)], np.zeros(len(pts)), np.zeros((len(pts), 3)))
    raster = raster_for(rectangle([0, 0, 2, 1]), 50)
    p = raster.points
    exact = 3.0 * p[:, 0] - 2.0 * p[:, 1] + 0.5
    grid = MeshSampler(mesh.points, mesh.cells, p)     # tensor-grid nodes: bilinear
    assert grid(3.0 * pts[:, 0] - 2.0 * pts[:, 1] + 0.5) == pytest.approx(exact, abs=1e-12)
    tris = MeshSampler(mesh.points + [[0.0, 1e-3]] * (np.arange(len(pts)) % 2)[:, None],
                       mesh.cells, p)                  # not a tensor grid: on triangles
    moved = mesh.points + [[0.0, 1e-3]] * (np.arange(len(pts)) % 2)[:, None]
    got = tris(3.0 * moved[:, 0] - 2.0 * moved[:, 1] + 0.5)
    ok = np.isfinite(got)
    assert ok.mean() > 0.95
    assert got[ok] == pytest.approx(exact[ok], abs=1e-12)


def test_mesh_sampler_takes_an_mfem_sample_mesh_with_repeated_edge_nodes():
    """An mfem solution's sample mesh repeats the nodes of shared (and curved) element edges;
    the sampler still places every point (matplotlib's trifinder refused such meshes on the
    annulus: 'Triangulation is invalid') and is exact for a field linear on the elements."""
    pytest.importorskip("mfem.ser")
    from stressgeo_plugins.reporters.plot_map import MeshSampler, raster_for

    from workbench import load_case, run_case

    res = run_case(load_case(read_case("annulus-pressure.toml") | {
        "solver": {"backend": "mfem", "h": 0.25, "order": 3},
        "output": {"formats": ["json"]}}), write=False, cache=False)
    assert res.ok, res.error
    mesh = res.solution.sample_mesh()
    assert len(np.unique(np.round(mesh.points, 9), axis=0)) < len(mesh.points)   # repeated
    p = raster_for(res.domain, 60).points
    sampler = MeshSampler(mesh.points, mesh.cells, p)
    got = sampler(2.0 * mesh.points[:, 0] - mesh.points[:, 1])
    ok = np.isfinite(got)
    assert ok.mean() > 0.97           # the rest: between the curved edge and its chords
    assert got[ok] == pytest.approx(2.0 * p[ok, 0] - p[ok, 1], abs=1e-9)


def test_discrete_psi_facets_are_planar(rendered):
    """ψ is affine on each loop (theory.md §9): the facets drawn in psi.png are flat."""
    from stressgeo_plugins.reporters.plot_grains import discrete_psi

    from workbench import load_case, run_case

    raw = picture_cases()["discrete"]
    raw["output"] = {"formats": ["json"]}
    result = run_case(load_case(raw, base_dir=ROOT / "cases"), write=False)
    polys, heights = discrete_psi(result)
    flat = [p for p, h in zip(polys, heights, strict=True) if np.isfinite(h)]
    assert len(flat) > 100
    span = np.nanmax(heights) - np.nanmin(heights)
    for p in flat:
        A = np.column_stack([p[:, 0], p[:, 1], np.ones(len(p))])
        coef, *_ = np.linalg.lstsq(A, p[:, 2], rcond=None)
        assert np.abs(A @ coef - p[:, 2]).max() < 1e-9 * span


def test_unknown_figure_and_options_are_case_errors():
    from workbench import load_case
    from workbench.errors import CaseError

    raw = read_case("demo.toml")
    raw["output"] = {"formats": ["png"], "png": {"figures": ["stress", "sunset"]}}
    with pytest.raises(CaseError, match="sunset"):
        load_case(raw, base_dir=ROOT / "cases")
    raw["output"] = {"formats": ["json"], "png": {"width": 800}}
    with pytest.raises(CaseError, match="not in output.formats"):
        load_case(raw, base_dir=ROOT / "cases")
    raw["output"] = {"formats": ["png"], "png": {"cmaps": {"stress": "nocolour"}}}
    with pytest.raises(CaseError, match="nocolour"):
        load_case(raw, base_dir=ROOT / "cases")


# ------------------------------------------------------------------ HTML pages in a browser
LOCAL_SCHEMES = {"file", "data", "about", "blob", "chrome", "chrome-extension", "devtools"}


@pytest.fixture(scope="module")
def browser(chromium_driver_paths, tmp_path_factory):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium, driver = chromium_driver_paths
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(chromium)
    for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run", "--disable-default-apps",
                f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    b = webdriver.Chrome(service=Service(str(driver)), options=opts)
    yield b
    b.quit()


def _requests(browser) -> set[str]:
    """URLs of every request the browser sent since the last call (DevTools log)."""
    urls = set()
    for entry in browser.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg["method"] in ("Network.requestWillBeSent", "Network.webSocketCreated"):
            urls.add(msg["params"].get("request", {}).get("url") or msg["params"].get("url"))
    return urls


def _assert_local(urls: set[str]) -> None:
    from urllib.parse import urlparse

    away = [u for u in urls if urlparse(u).scheme not in LOCAL_SCHEMES
            and urlparse(u).hostname not in ("localhost", "127.0.0.1")]
    assert not away, f"requests left the machine: {away}"


@pytest.mark.requires("selenium")
@pytest.mark.parametrize("case", list(EXPECTED))
def test_case_page_in_chromium(rendered, browser, case):
    root, _, _ = rendered
    folder = root / case
    report = json.loads((folder / "report.json").read_text())
    _requests(browser)
    browser.get((folder / "index.html").as_uri())
    images = browser.execute_script(
        "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, "
        "i.naturalWidth])")
    assert {src.removesuffix(".png") for src, _, _ in images} == EXPECTED[case]
    for src, complete, width in images:
        assert complete and width > 0, f"{case}: {src} did not load"
    from stressgeo_plugins.reporters.html_numbers import verdict_of

    label, reasons, _ = verdict_of(report)      # the report's verdict, read as the page does
    verdict = browser.find_element("id", "verdict").text
    assert report["verdict"] == report["classification"]["type"]
    assert verdict == f"verdict: {report['verdict']}"
    basis = browser.find_element("id", "basis").text
    assert reasons and reasons[0] in basis
    # the verdict and its reasons come before the numbers, which come before the figures
    order = browser.execute_script(
        "const y = id => document.getElementById(id).getBoundingClientRect().top;"
        "return [y('verdict'), y('numbers'), document.images.length ? "
        "document.images[0].getBoundingClientRect().top : 1e9];")
    assert order == sorted(order), order
    # key numbers as tables, each fitting the page's width; report.json linked, not printed
    tables = browser.execute_script(
        "return Array.from(document.querySelectorAll('#numbers table')).map(t => "
        "[t.rows.length, t.getBoundingClientRect().right <= window.innerWidth + 1])")
    assert len(tables) >= 3 and all(rows >= 1 and fits for rows, fits in tables), tables
    numbers = browser.find_element("id", "numbers").text
    assert "{'" not in numbers and "maps." not in numbers
    if "solver" in report:
        assert str(report["solver"]["dofs"]) in numbers
    width = browser.execute_script("return document.documentElement.scrollWidth <= "
                                   "window.innerWidth + 1")
    assert width, "the page scrolls sideways"
    case_text = browser.find_element("id", "case-file").text
    assert f'"{case}"' in case_text and "fabric" in case_text
    body = browser.find_element("tag name", "body").text
    assert f"{report['solver']['dofs']}" in body if "solver" in report else True
    links = [a.get_attribute("href") for a in browser.find_elements("tag name", "a")]
    assert (folder / "report.json").as_uri() in links
    for link in links:
        assert Path(link.removeprefix("file://")).exists(), link
    resources = browser.execute_script(
        "return performance.getEntriesByType('resource').map(e => e.name)")
    assert all(r.startswith("file://") for r in resources), resources
    _assert_local(_requests(browser))


@pytest.mark.requires("selenium")
def test_folder_index_lists_every_run(rendered, browser):
    root, _, _ = rendered
    proc = subprocess.run([sys.executable, "-m", "workbench.cli.main", "report", str(root)],
                          env=_quiet_env(), cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    _requests(browser)
    browser.get((root / "index.html").as_uri())
    rows = browser.find_elements("css selector", "#runs tr")[1:]
    assert len(rows) == len(EXPECTED)
    seen = {}
    for row in rows:          # one row per output folder, named by the folder
        link = row.find_element("tag name", "a")
        seen[link.text] = (row.find_element("class name", "verdict-cell").text,
                           link.get_attribute("href"))
    assert len(seen) == len(rows)
    for case in EXPECTED:
        report = json.loads((root / case / "report.json").read_text())
        from stressgeo_plugins.reporters.html_numbers import verdict_of

        verdict, href = seen[case]
        assert verdict == verdict_of(report)[0]
        assert href == (root / case / "index.html").as_uri()
    _assert_local(_requests(browser))
    missing = subprocess.run([sys.executable, "-m", "workbench.cli.main", "report",
                              str(root / "nowhere")], env=_quiet_env(), cwd=ROOT,
                             capture_output=True, text=True)
    assert missing.returncode == 2 and "no such folder" in missing.stderr


def test_verdict_maps_reported_on_the_sample_grid_are_placed_where_they_belong():
    """The classification's maps (ij order, x slowest, null outside Ω) land on the right
    pixels: a map of x + 10 y reads back x + 10 y at each raster point."""
    from types import SimpleNamespace

    from stressgeo_plugins.reporters.plot_fields import Scene, _verdict_maps

    xs, ys = np.linspace(0.05, 1.95, 20), np.linspace(0.05, 0.95, 10)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    inside = ((X - 1) ** 2 + (Y - 0.5) ** 2 > 0.04).ravel()
    val = (X + 10 * Y).ravel()
    maps = {"x": xs.tolist(), "y": ys.tolist(), "shape": [20, 10], "inside": inside.tolist(),
            "min_eigenvalue_ratio": [float(v) if i else None for v, i in zip(val, inside,
                                                                              strict=True)],
            "k_star": [0.0] * 200, "prediction_region": [1 if v > 8 else 0 for v in val]}
    result = SimpleNamespace(classification=SimpleNamespace(numbers={"maps": maps}))
    raster, got = _verdict_maps(Scene(result))
    p = raster.points
    assert len(p) == inside.sum()
    assert got["min_eigenvalue_ratio"] == pytest.approx(p[:, 0] + 10 * p[:, 1])
    assert np.array_equal(got["prediction_region"] == 1, p[:, 0] + 10 * p[:, 1] > 8)


def test_curves_from_numbers_other_stages_report(tmp_path):
    """Saint-Venant decay and baselines' errors are drawn from report.json's numbers when
    present (the verdict's behaviour tests, the comparison's baselines) and skipped when not."""
    from stressgeo_plugins.reporters.plot_curves import bands_figure, saint_venant_figure
    from stressgeo_plugins.reporters.png_report import save_figure

    assert saint_venant_figure({"classification": {}}, "x") is None
    assert bands_figure({}, "x") is None
    z = np.linspace(0.1, 1.0, 8)
    sv = {"test": "saint_venant", "medium": "continuum",
          "numbers": {"depths": z.tolist(), "amplitude": np.exp(-2 * np.pi * z).tolist(),
                      "amplitude_exact": np.exp(-2 * np.pi * z).tolist(), "wavelength": 1.0,
                      "decay_length_over_wavelength": 1 / (2 * np.pi)}}
    report = {"classification": {"behaviour": {"tests": [sv]}},
              "comparison": {"by_distance_from_boundary": [
                  {"from_widths": 0.0, "to_widths": 1.0, "sigma_l2_rel": 0.9},
                  {"from_widths": 1.0, "to_widths": None, "sigma_l2_rel": 0.4}],
                  "baselines": {"uniform": {"by_distance_from_boundary": [
                      {"from_widths": 0.0, "to_widths": 1.0, "sigma_l2_rel": 1.0},
                      {"from_widths": 1.0, "to_widths": None, "sigma_l2_rel": 0.8}]}}}}
    fig = saint_venant_figure(report, "sv")
    ax = fig.axes[0]
    assert len(ax.lines) == 2 and ax.get_yscale() == "log"
    assert ax.lines[0].get_ydata() == pytest.approx(np.exp(-2 * np.pi * z))
    save_figure(fig, tmp_path / "sv.png", 80)
    fig = bands_figure(report, "bands")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0–1", "≥ 1"]
    heights = sorted(round(p.get_height(), 6) for p in ax.patches)
    assert heights == [0.4, 0.8, 0.9, 1.0]
    save_figure(fig, tmp_path / "bands.png", 80)
    assert _pixels(tmp_path / "bands.png").std() > 12


def test_mohr_coulomb_mobilised_friction_closed_form():
    """(σ1-σ2)/((σ1+σ2) sin φ), tan φ = μ: 1 on the envelope (theory.md §8)."""
    from types import SimpleNamespace

    from stressgeo_plugins.reporters.plot_fields import Scene, mohr_coulomb_mobilised

    mu = 0.5
    sin_phi = mu / np.sqrt(1 + mu * mu)
    # a stress on the envelope: σ1 - σ2 = sin φ (σ1 + σ2) with σ2 = 1
    s1 = (1 + sin_phi) / (1 - sin_phi)
    scene = Scene(SimpleNamespace(extra={"coulomb": {"checked": True, "mu": mu}}))
    scene.__dict__["stress"] = np.array([[2.0, 1.0, 0.0], [s1, 1.0, 0.0], [1.0, s1, 0.0],
                                         [1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]])
    got = mohr_coulomb_mobilised(scene)
    assert got == pytest.approx([0.5 / (sin_phi * 1.5), 1.0, 1.0, 0.0, np.inf])
