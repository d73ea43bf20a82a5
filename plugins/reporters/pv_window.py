"""The off-screen pyvista plotter of a run: the render window class chosen before VTK loads,
VTK's messages kept off stderr, and one plotter reused for every panel of every figure.

VTK picks its OpenGL window class from ``VTK_DEFAULT_OPENGL_WINDOW`` when it first loads: EGL
(``vtkEGLRenderWindow``: a GPU or Mesa's EGL, no X server) is tried first; where EGL cannot
open a display, OSMesa (``vtkOSOpenGLRenderWindow``, Debian's ``libosmesa6``) renders in
software. A user's own choice of the variable is kept. The choice is tested once per process
in a child interpreter (a failed EGL start would leave VTK's error text on stderr and a broken
window behind), so a run never prints a VTK or X line.
"""

from __future__ import annotations

import os
import subprocess
import sys
from functools import lru_cache

import numpy as np

from workbench.errors import ReportError

#: window classes tried in order
WINDOWS = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
ENV = "VTK_DEFAULT_OPENGL_WINDOW"

_PROBE = """
import vtkmodules.vtkRenderingOpenGL2, vtkmodules.vtkRenderingCore as rc
w = rc.vtkRenderWindow(); w.SetOffScreenRendering(1); w.SetSize(8, 8)
w.AddRenderer(rc.vtkRenderer()); w.Render()
print(w.GetClassName())
"""


class RendererUnavailable(ReportError):
    """No off-screen OpenGL window works here (no EGL and no OSMesa)."""


@lru_cache(maxsize=1)
def window_class() -> str:
    """The window class this process renders with, set in the environment before VTK loads
    (a user's ``VTK_DEFAULT_OPENGL_WINDOW`` is kept as it is)."""
    if os.environ.get(ENV):
        return os.environ[ENV]
    if "vtkmodules.vtkRenderingOpenGL2" in sys.modules:
        raise RendererUnavailable("VTK was loaded before the png reporter chose its off-screen "
                                  f"window; set {ENV} (e.g. vtkEGLRenderWindow) first")
    tried = []
    for name in WINDOWS:
        env = dict(os.environ, **{ENV: name})
        env.pop("DISPLAY", None)
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              text=True, timeout=120)
        if proc.returncode == 0 and proc.stdout.strip().endswith(name):
            os.environ[ENV] = name
            return name
        tried.append(f"{name}: {(proc.stderr.strip().splitlines() or ['failed'])[-1][:160]}")
    raise RendererUnavailable("no off-screen OpenGL window for pyvista (" + "; ".join(tried) +
                              "); install Debian's libosmesa6 (apt-get install libosmesa6) "
                              "or choose renderer = \"matplotlib\" in [output.png]")


def font_file() -> str | None:
    """A TrueType font with Greek letters (σ, ψ, τ): matplotlib's DejaVu Sans."""
    from pathlib import Path

    import matplotlib

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
    return str(path) if path.is_file() else None


def style_text(prop, font: str | None, size: int | None = None) -> None:
    """Black text in the Greek-capable font on a VTK text property."""
    if font:
        prop.SetFontFamily(4)       # VTK_FONT_FILE
        prop.SetFontFile(font)
    prop.SetColor(0.0, 0.0, 0.0)
    prop.ShadowOff()
    if size:
        prop.SetFontSize(size)


def _silence_vtk() -> None:
    """VTK's warnings and errors go to a string window (kept, not printed): a figure is
    either written or its reporter fails with a message of its own."""
    from vtkmodules.vtkCommonCore import vtkObject, vtkStringOutputWindow

    win = vtkStringOutputWindow()
    vtkStringOutputWindow.SetInstance(win)
    vtkObject.GlobalWarningDisplayOff()


class Canvas:
    """One off-screen pyvista plotter, resized and cleared for each panel; ``panel`` returns
    the rendered RGB image of whatever the caller added."""

    def __init__(self):
        window_class()
        import pyvista as pv

        _silence_vtk()
        pv.OFF_SCREEN = True
        self.pv = pv
        # software OpenGL pays for every multisample (and VTK's off-screen builds replace
        # FXAA by supersampling): one sample, no anti-aliasing
        theme = pv.themes.Theme()
        theme.multi_samples = 1
        theme.anti_aliasing = None
        self.plotter = pv.Plotter(off_screen=True, window_size=(400, 300), theme=theme)
        self.plotter.set_background("white")
        self.plotter.enable_lightkit()
        self.panels, self.size = 0, (400, 300)
        self.font = font_file()

    def start(self, width: int, height: int):
        """A cleared plotter for a panel of this size (drawn by :meth:`image`)."""
        p = self.plotter
        p.clear()
        p.camera_set = True          # the caller places the camera; no reset on render
        self.size = (int(width), int(height))
        return p

    def image(self) -> np.ndarray:
        """The panel, rendered once at its size, as RGB."""
        self.panels += 1
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

        win = self.plotter.render_window
        win.SetSize(*self.size)
        win.Render()
        grab = vtkWindowToImageFilter()
        grab.SetInput(win)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        out = grab.GetOutput()
        w, h, _ = out.GetDimensions()
        img = vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)
        return np.ascontiguousarray(img[::-1, :, :3])

    def close(self) -> None:
        self.plotter.close()


_canvas: Canvas | None = None


def canvas() -> Canvas:
    """The process's plotter (created on first use, reused by every later figure)."""
    global _canvas
    if _canvas is None:
        _canvas = Canvas()
    return _canvas
