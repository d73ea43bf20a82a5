"""The ``stressgeo`` program: process settings that must come before numpy and scipy are
imported, then the command line (:mod:`workbench.cli.main`). A Python caller of the API keeps
its own settings; only this program makes them."""

from __future__ import annotations

import importlib.util
import os
import sys

#: numpy's OpenBLAS keeps its worker threads spinning for 2^28 cycles after start-up and after
#: every call before they sleep, a core's worth of CPU that no stage uses; 2^4 cycles lets them
#: sleep at once, the wall time the same or shorter. Set only when the user has not set it.
BLAS_SETTINGS = {"OPENBLAS_THREAD_TIMEOUT": "4"}

#: numpy submodules that scipy's array-API layer touches when scipy.sparse is imported (it
#: reads every public attribute of numpy) and that no stage uses: numpy.f2py compiles some
#: hundred regular expressions, numpy.testing loads unittest, about a sixth of a small run.
#: They are bound as lazy modules, executed on their first use (importlib.util.LazyLoader);
#: where a scipy does not touch them, binding them costs nothing.
LAZY_MODULES = ("numpy.f2py", "numpy.testing")


def _bind_lazily(name: str) -> None:
    if name in sys.modules:
        return
    parent, _, child = name.rpartition(".")
    __import__(parent)
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
        return
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    # what `import numpy.f2py` does besides; numpy's own __getattr__ would import it again
    setattr(sys.modules[parent], child, module)


def main() -> int:
    for name, value in BLAS_SETTINGS.items():
        os.environ.setdefault(name, value)
    for name in LAZY_MODULES:
        _bind_lazily(name)
    from workbench.cli.main import main as command_line

    return command_line()
