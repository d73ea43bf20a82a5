"""Backend ``richardson``: two solves of a second-order backend (``base``, default ``fd``)
at h and h/2, the stress combined by Richardson extrapolation, σ = σ_{h/2} + (σ_{h/2} − σ_h)/3.
Only σ: fd's stress error is O(h²) (it falls 3.9x per halving on the example case), while
its ψ error falls faster than h² there, so ψ is the fine solve's. It
shows a Backend: a Params schema, ``solve(problem, params) -> Solution``, a Solution
subclass answering ψ and σ at any points, and another component found through the public
registry rather than by importing its module."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field

from workbench import Backend, Params, Solution
from workbench.errors import CaseError
from workbench.plugin.registry import default_registry


class RichardsonParams(Params):
    base: str = Field(default="fd", description="second-order backend solved twice")
    h: float = Field(gt=0, description="coarse grid spacing (the fine one is h/2)")


class RichardsonSolution(Solution):
    """σ extrapolated from a coarse and a fine solution, ψ the fine one's; the sampled mesh
    and the quadrature are the fine solution's, with these values."""

    def __init__(self, coarse: Solution, fine: Solution):
        super().__init__(backend="richardson", dofs=coarse.dofs + fine.dofs,
                         residual=max(coarse.residual, fine.residual),
                         info={"base": fine.backend, "fine": fine.info})
        self.coarse, self.fine = coarse, fine

    def psi(self, points: np.ndarray) -> np.ndarray:
        return self.fine.psi(points)

    def stress(self, points: np.ndarray) -> np.ndarray:
        return self._extrapolate(self.fine.stress(points), points)

    def _extrapolate(self, fine: np.ndarray, points: np.ndarray) -> np.ndarray:
        return fine + (fine - self.coarse.stress(points)) / 3.0

    def quadrature(self):
        q = self.fine.quadrature()
        return type(q)(q.points, q.weights, q.psi, self._extrapolate(q.stress, q.points))

    def sample_mesh(self):
        m = self.fine.sample_mesh()
        return type(m)(m.points, m.cells, m.psi, self._extrapolate(m.stress, m.points))


class RichardsonBackend(Backend):
    name = "richardson"
    description = "stress by Richardson extrapolation of a second-order backend at h, h/2 (example)"
    Params = RichardsonParams
    shapes = ("rectangle",)

    def solve(self, problem: Any, params: RichardsonParams) -> RichardsonSolution:
        if params.base == self.name:
            raise CaseError("base cannot be richardson itself", key="solver.base")
        base = default_registry().get("backend", params.base)
        base_params = base.Params
        coarse = base().solve(problem, base_params.model_validate({"h": params.h}))
        fine = base().solve(problem, base_params.model_validate({"h": params.h / 2}))
        return RichardsonSolution(coarse, fine)
