"""Benchmark: seconds per png figure, the first of a process and the later ones, per renderer.

Each renderer (``[output.png] renderer``: pyvista for the fields and the packing, matplotlib
for everything) draws the picture tests' cases (tests/outputs/test_pictures.py) in a fresh
process, so the first figure pays what a run pays once (the plotting imports, VTK's shader
compilation) and the later ones what each further figure costs. Printed per figure: wall
seconds and CPU seconds of the process (on a shared machine, CPU is the steadier figure).
Also a packing of 10⁵ grains drawn by the pyvista network figure.

Run: .venv/bin/python benchmarks/bench_figures.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: the aim: every figure after a process's first within this many wall seconds
LATER_TARGET = 1.5
RENDERERS = ("pyvista", "matplotlib")


def time_case(raw: dict, name: str, renderer: str, width: int = 1400) -> list[dict]:
    """Run a case (no files), then draw and write each of its figures; one row per figure."""
    import tempfile

    from stressgeo_plugins.reporters.png_report import PNGParams, build_figures, save_figure

    from workbench import load_case, run_case

    raw = dict(raw, output={"formats": ["json"]})
    result = run_case(load_case(raw, base_dir=ROOT / "cases", file=f"{name}.toml"),
                      write=False)
    params = PNGParams(width=width, dpi=110, renderer=renderer)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        figs = build_figures(result, params)
        while True:
            c0, w0 = time.process_time(), time.perf_counter()
            try:
                fig_name, fig = next(figs)
            except StopIteration:
                break
            if fig is None:
                continue
            save_figure(fig, Path(tmp) / f"{fig_name}.png", params.dpi)
            rows.append({"case": name, "figure": fig_name, "cpu": time.process_time() - c0,
                         "wall": time.perf_counter() - w0})
    return rows


def big_packing_rows(grains: int = 100_000) -> list[dict]:
    """The pyvista network figure of a synthetic packing of about ``grains`` grains."""
    from stressgeo_plugins.reporters.pv_packing import network_figure

    from workbench import load_case, run_case

    side = float(round((grains * 1.0) ** 0.5))
    raw = {"case": {"name": f"packing-{grains}"},
           "packing": {"source": "synthetic", "size": [side, side], "seed": 1},
           "fabric": {"estimator": "loop", "kernel_width": 8.0},
           "domain": {"shape": "packing", "region": "box"},
           "output": {"formats": ["json"]}}
    result = run_case(load_case(raw, base_dir=ROOT / "cases"), write=False)
    assert result.ok, result.error
    n = len(result.fabric.network.packing.centers)
    c0, w0 = time.process_time(), time.perf_counter()
    fig = network_figure(result, 1400)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        fig.savefig(Path(tmp) / "network.png")
    return [{"case": f"{n} grains", "figure": "network", "cpu": time.process_time() - c0,
             "wall": time.perf_counter() - w0}]


def _child(renderer: str, big: bool) -> list[dict]:
    from tests.outputs.test_pictures import picture_cases

    rows = []
    for name, raw in picture_cases().items():
        rows += time_case(raw, name, renderer)
    if big and renderer == "pyvista":
        rows += big_packing_rows()
    return rows


def run_renderer(renderer: str, big: bool = True) -> list[dict]:
    """The rows of one renderer, measured in a fresh interpreter."""
    code = (f"import json, sys; sys.path.insert(0, {str(ROOT)!r}); from benchmarks."
            f"bench_figures import _child; print('ROWS' + json.dumps(_child({renderer!r}, "
            f"{big!r})))")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-3000:])
    line = next(s for s in proc.stdout.splitlines() if s.startswith("ROWS"))
    rows = json.loads(line[4:])
    for k, r in enumerate(rows):
        r["renderer"], r["first"] = renderer, k == 0
    return rows


def print_table(rows: list[dict]) -> None:
    print(f"{'renderer':<11} {'case':<14} {'figure':<13} {'wall s':>7} {'CPU s':>7}")
    for r in rows:
        mark = "  (first of the process)" if r["first"] else ""
        print(f"{r['renderer']:<11} {r['case']:<14} {r['figure']:<13} {r['wall']:7.3f} "
              f"{r['cpu']:7.3f}{mark}")
    for renderer in sorted({r["renderer"] for r in rows}):
        mine = [r for r in rows if r["renderer"] == renderer]
        later = sorted(r["wall"] for r in mine if not r["first"])
        if later:
            print(f"{renderer}: first figure {mine[0]['wall']:.2f} s; later figures median "
                  f"{later[len(later) // 2]:.2f} s, max {later[-1]:.2f} s "
                  f"({len(later)} figures)")


@pytest.mark.slow
def test_later_figures_within_the_aim():
    rows = [r for name in RENDERERS for r in run_renderer(name)]
    print_table(rows)
    slow = [(r["renderer"], r["case"], r["figure"], round(r["wall"], 2)) for r in rows
            if not r["first"] and r["figure"] != "comparison" and r["wall"] > LATER_TARGET]
    assert not slow, f"figures over {LATER_TARGET} s after the first: {slow}"


if __name__ == "__main__":
    print_table([r for name in RENDERERS for r in run_renderer(name, big="--no-big" not in
                                                               sys.argv)])
