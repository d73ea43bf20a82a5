"""The ``stressgeo`` program: process settings that must come before numpy is imported, then
the command line (:mod:`workbench.run.cli`)."""

from __future__ import annotations

import os

#: numpy's OpenBLAS keeps its worker threads spinning for 2^28 cycles after start-up and after
#: every call before they sleep: 0.2 s of a core in the small fd run, 0.75 s in a 7 s mfem run
#: (measured, README "Speed"). 2^4 cycles lets them sleep at once, with the wall time the same
#: or shorter. Set only when the user has not set it, and only for this program: a Python
#: caller of the API keeps its own settings.
BLAS_SETTINGS = {"OPENBLAS_THREAD_TIMEOUT": "4"}


def main() -> int:
    for name, value in BLAS_SETTINGS.items():
        os.environ.setdefault(name, value)
    from workbench.run.cli import main as command_line

    return command_line()
