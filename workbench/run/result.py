"""What a run produced: the report numbers and the live fields, for files and notebooks."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from workbench.errors import CaseError, StressgeoError
from workbench.run.failures import as_workbench_error, failure_fields
from workbench.version import __version__

if TYPE_CHECKING:
    from workbench.case.loader import Case
    from workbench.continuum.fabric import FabricField
    from workbench.continuum.problem import Problem
    from workbench.continuum.solution import Solution
    from workbench.continuum.verdict import Classification
    from workbench.geometry.domain import Domain
    from workbench.grains.forces import ForceSolution
    from workbench.grains.packing import Packing


@dataclass
class RunResult:
    """Everything a run produced: report numbers and the live fields (for notebooks)."""

    case: Case
    domain: Domain | None
    stages: dict[str, float] = field(default_factory=dict)
    fabric: FabricField | None = None
    fabric_summary: dict | None = None
    packing: Packing | None = None
    forces: ForceSolution | None = None  # the grain-scale solve of [discrete]
    classification: Classification | None = None
    problem: Problem | None = None
    solution: Solution | None = None
    errors: dict | None = None
    error: StressgeoError | None = None
    #: the stage that failed (None when the run is ok)
    failed_stage: str | None = None
    outputs: list[Path] = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.error is None

    def fields(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """ψ, σ and F at points (N, 2), from whatever the run computed."""
        pts = np.asarray(points, dtype=float)
        out: dict[str, np.ndarray] = {}
        if self.fabric is not None:
            out.update(self.fabric.evaluate(pts).components)
        if self.solution is not None:
            out["psi"] = self.solution.psi(pts)
            s = self.solution.stress(pts)
            out.update(sigma_xx=s[:, 0], sigma_yy=s[:, 1], sigma_xy=s[:, 2])
        return out

    def report(self) -> dict:
        c = self.case
        rep: dict = {
            "stressgeo": __version__,
            "case": {"name": c.name, "file": c.file},
            "status": "ok" if self.ok else "failed",
            **failure_fields(self.error, self.failed_stage),
        }
        if self.domain is not None:
            rep["domain"] = {"shape": self.domain.shape, **self.domain.params,
                             "parts": self.domain.parts, "diameter": self.domain.diameter}
        if self.classification is not None:
            rep["verdict"] = self.classification.verdict
            rep["classification"] = self.classification.numbers
        if self.fabric_summary is not None:
            rep["fabric"] = self.fabric_summary
        if self.solution is not None:
            s = self.solution
            rep["solver"] = {"backend": s.backend, "dofs": s.dofs, "residual": s.residual,
                             "seconds": self.stages.get("solve"),
                             "params": c.params["solver"].model_dump(), **s.info}
        if self.errors is not None:
            rep["errors"] = self.errors
        rep.update(self.extra)
        rep["stages"] = dict(self.stages)
        rep["files"] = sorted({p.name for p in self.outputs} | {"report.json"})
        return rep

    def _component(self, stage: str) -> str | None:
        """The plugin that runs a stage ("backend 'fd'"), or None for the core's own."""
        m = self.case.model
        named = {"packing": ("packing", m.packing.source if m.packing else None),
                 "fabric": ("fabric", m.fabric.estimator),
                 "solve": ("backend", m.solver.backend if m.solver else None)}
        kind, name = named.get(stage, ("reporter", stage.removeprefix("report:"))
                               if stage.startswith("report:") else (None, None))
        if name is None:
            return None
        from workbench.run.stages import component

        return component(kind, name)

    def fail(self, exc: BaseException, stage: str) -> None:
        """Record the first failure of the run, as a workbench error of that stage."""
        if self.error is None:
            err = as_workbench_error(exc, stage, self._component(stage))
            if not isinstance(err, CaseError) and self.case.file not in str(err):
                try:  # name the case file in every message
                    named = type(err)(f"{self.case.file}: {stage}: {err}")
                    named.__cause__ = err.__cause__ or err
                    err = named
                except TypeError:  # an error class with another signature: keep it as is
                    pass
            self.error = err
            self.failed_stage = stage
