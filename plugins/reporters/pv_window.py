"""The off-screen pyvista plotter of a run: the render window class chosen before VTK loads,
VTK's messages kept off stderr, and one plotter reused for every panel of every figure.

VTK picks its OpenGL window class from ``VTK_DEFAULT_OPENGL_WINDOW``: EGL
(``vtkEGLRenderWindow``: a GPU or Mesa's EGL, no X server) is set before VTK first loads and
tried first; where EGL cannot make a context, OSMesa (``vtkOSOpenGLRenderWindow``, Debian's
``libosmesa6``) renders in software (VTK reads the variable again for each new window). A
user's own choice of the variable is kept. VTK's messages go to a string window, and the C
libraries' stderr is held while a window is tried, so a run never prints a VTK, EGL or X line.
"""

from __future__ import annotations

import os
import sys
import tempfile
from contextlib import contextmanager
from functools import lru_cache

import numpy as np

from workbench.errors import ReportError

#: window classes tried in order
WINDOWS = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
ENV = "VTK_DEFAULT_OPENGL_WINDOW"


class RendererUnavailable(ReportError):
    """No off-screen OpenGL window works here (no EGL and no OSMesa)."""


@contextmanager
def held_stderr():
    """File descriptor 2 pointed at a scratch file while the block runs (what C libraries
    print there, EGL's and Mesa's warnings, is kept out of the terminal); yields a function
    returning what was written."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as scratch:
        os.dup2(scratch.fileno(), 2)
        try:
            yield lambda: (scratch.seek(0), scratch.read().decode(errors="replace"))[1]
        finally:
            os.dup2(saved, 2)
            os.close(saved)


@lru_cache(maxsize=1)
def window_class() -> str:
    """The window class this process renders with: set in the environment before VTK loads,
    tried, and replaced by the next one where it cannot make an OpenGL context."""
    if "vtkmodules.vtkRenderingOpenGL2" not in sys.modules and not os.environ.get(ENV):
        os.environ[ENV] = WINDOWS[0]
    chosen = os.environ.get(ENV)
    with held_stderr() as said:
        import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (the OpenGL window factories)
        from vtkmodules.vtkRenderingCore import vtkRenderWindow

        _silence_vtk()
        order = [chosen] + [w for w in WINDOWS if w != chosen]
        for name in order:
            os.environ[ENV] = name
            win = vtkRenderWindow()
            win.SetOffScreenRendering(1)
            if win.GetClassName() == name and win.SupportsOpenGL():
                win.Finalize()
                return name
        text = said()
    raise RendererUnavailable("no off-screen OpenGL window for pyvista (tried "
                              f"{', '.join(order)}: {text.strip()[-300:] or 'no context'}); "
                              "install Debian's libosmesa6 (apt-get install libosmesa6) or "
                              "choose renderer = \"matplotlib\" in [output.png]")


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
        if self.panels == 1:        # the first render compiles the shaders: hold what C says
            with held_stderr():
                win.Render()
        else:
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
