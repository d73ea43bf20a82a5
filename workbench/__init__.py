"""stressgeo's core: plugin contract, case files, geometry, continuum and grain mechanics, runs.

``from workbench import hookimpl`` (all a plugin module needs to register) imports pluggy
only; the rest of the public API loads on first use.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from workbench.plugin.hookspecs import hookimpl
from workbench.version import __version__

#: public name -> module that defines it (loaded on first access)
_PUBLIC = {
    "Backend": "workbench.plugin.components",
    "Command": "workbench.plugin.components",
    "Component": "workbench.plugin.components",
    "Context": "workbench.plugin.components",
    "DomainReader": "workbench.plugin.components",
    "FabricEstimator": "workbench.plugin.components",
    "PackingSource": "workbench.plugin.components",
    "Params": "workbench.plugin.components",
    "Reporter": "workbench.plugin.components",
    "Case": "workbench.case.loader",
    "Expression": "workbench.case.schema",
    "load_case": "workbench.case.loader",
    "StressgeoError": "workbench.errors",
    "FabricField": "workbench.continuum.fabric",
    "FabricSample": "workbench.continuum.fabric",
    "QuadratureSample": "workbench.continuum.solution",
    "SampleMesh": "workbench.continuum.solution",
    "Solution": "workbench.continuum.solution",
    "RunResult": "workbench.run.result",
    "run_case": "workbench.run.runner",
}

__all__ = [
    "Backend", "Case", "Command", "Component", "Context", "DomainReader", "Expression",
    "FabricEstimator", "FabricField", "FabricSample", "PackingSource", "Params",
    "QuadratureSample", "Reporter", "RunResult", "SampleMesh", "Solution", "StressgeoError",
    "__version__", "hookimpl", "load_case", "run_case",
]


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")


if TYPE_CHECKING:  # pragma: no cover
    from workbench.case.loader import Case, load_case
    from workbench.case.schema import Expression
    from workbench.continuum.fabric import FabricField, FabricSample
    from workbench.continuum.solution import QuadratureSample, SampleMesh, Solution
    from workbench.errors import StressgeoError
    from workbench.plugin.components import (
        Backend,
        Command,
        Component,
        Context,
        DomainReader,
        FabricEstimator,
        PackingSource,
        Params,
        Reporter,
    )
    from workbench.run.result import RunResult
    from workbench.run.runner import run_case
