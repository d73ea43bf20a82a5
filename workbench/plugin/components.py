"""Base classes of the kinds of pipeline component that plugins contribute.

A component is a class with a unique ``name`` (what case files write), a ``Params`` pydantic
model (its keys in the case file, validated with the case: unknown keys and wrong types are
errors naming the key) and one method doing its stage's job. Every attribute the core reads
is declared here or in a capability of :mod:`workbench.plugin.capabilities`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from pydantic import BaseModel, ConfigDict

if TYPE_CHECKING:
    from workbench.continuum.fabric import FabricField
    from workbench.continuum.problem import Problem
    from workbench.continuum.solution import Solution
    from workbench.geometry.domain import Domain
    from workbench.grains.packing import Packing


def _type_name(annotation) -> str:
    """A readable type: Literal options spelled out, nested models as 'table'."""
    import re
    import typing

    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(annotation))
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "table"
    if isinstance(annotation, type) and origin is None:
        return annotation.__name__
    text = str(annotation).replace("typing.", "")
    text = re.sub(r"Literal\[([^\]]*)\]", lambda m: m.group(1).replace(", ", " | "), text)
    return re.sub(r"(\w+\.)+(\w+)", r"\2", text)


class Params(BaseModel):
    """Base of component parameter schemas: strict types, finite floats, no unknown keys."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False,
                              defer_build=True)


class NoParams(Params):
    pass


class Context:
    """What a component may need from the run besides its parameters."""

    def __init__(self, case_dir: Path, packing_loader=None):
        self.case_dir = Path(case_dir)
        self._packing_loader = packing_loader
        self._packing = None

    def resolve(self, path: str | Path) -> Path:
        """A path from the case file, relative to the case file's folder."""
        p = Path(path)
        return p if p.is_absolute() else self.case_dir / p

    @property
    def packing(self) -> Packing:
        """The case's packing, loaded on first use (so cases that do not need it never load it)."""
        if self._packing is None:
            if self._packing_loader is None:
                from workbench.errors import CaseError

                raise CaseError("this fabric estimator needs a [packing] section", key="packing")
            self._packing = self._packing_loader()
        return self._packing


class Component:
    """What every component declares; ``kind`` is set by each base class below."""

    kind: ClassVar[str]
    #: the name case files use; unique within its kind
    name: ClassVar[str]
    #: one line for ``stressgeo plugins``
    description: ClassVar[str] = ""
    #: the component's keys in its case-file section
    Params: ClassVar[type[Params]] = NoParams
    #: Python packages the component imports when it runs, with the install hint for each
    #: (checked, without importing, when a case names the component)
    requires: ClassVar[dict[str, str]] = {}

    @classmethod
    def missing_requirements(cls) -> list[tuple[str, str]]:
        """(package, install hint) for each required package that is not installed."""
        from importlib.util import find_spec

        return [(mod, hint) for mod, hint in cls.requires.items() if find_spec(mod) is None]

    @classmethod
    def parameter_summary(cls) -> dict[str, str]:
        """Parameter name -> type, default and description, for `stressgeo plugins`."""
        out = {}
        for key, f in cls.Params.model_fields.items():
            text = _type_name(f.annotation)
            text += ", required" if f.is_required() else \
                f", default {f.get_default(call_default_factory=True)!r}"
            if f.description:
                text += f": {f.description}"
            out[f.alias or key] = text
        return out


class PackingSource(Component):
    """Reads or makes a packing of grains."""

    kind = "packing"

    def load(self, params: Any, context: Context) -> Packing:
        raise NotImplementedError


class FabricEstimator(Component):
    """Turns the case's data (expressions or a packing) into a fabric field F(r)."""

    kind = "fabric"
    #: True when estimate() reads context.packing (a case without [packing] is then refused)
    needs_packing: ClassVar[bool] = False

    def estimate(self, params: Any, context: Context) -> FabricField:
        raise NotImplementedError


class Backend(Component):
    """Solves the continuum stress-geometry equation on a problem."""

    kind = "backend"
    #: domain shapes the backend can mesh
    shapes: ClassVar[tuple[str, ...]] = ("rectangle",)

    def solve(self, problem: Problem, params: Any) -> Solution:
        raise NotImplementedError


class Reporter(Component):
    """Writes one output format (the name is what `[output] formats` lists)."""

    kind = "reporter"

    def write(self, result: Any, outdir: Path, params: Any) -> list[Path]:
        """Write ``result`` (a workbench.RunResult: the plugin contract sits below the run
        layer, so it is not imported here) into ``outdir``; return the paths written."""
        raise NotImplementedError


class DomainReader(Component):
    """Reads a domain (its boundary pieces and their part names) from a file."""

    kind = "domain"
    #: file name endings the reader takes (".msh", ".geo", ...)
    suffixes: ClassVar[tuple[str, ...]] = ()

    def read(self, path: Path) -> Domain:
        raise NotImplementedError


class Command(Component):
    """A ``stressgeo`` subcommand that is not a stage: ``name`` is the word on the command
    line, ``description`` its help line and ``example`` the epilog of its ``--help``."""

    kind = "command"
    #: one example invocation, shown under ``stressgeo NAME --help``
    example: ClassVar[str] = ""

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Add the command's options to its subparser."""

    def run(self, args: argparse.Namespace) -> int:
        """Do the command's work; return the exit status."""
        raise NotImplementedError
