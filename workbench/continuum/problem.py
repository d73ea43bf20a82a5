"""The continuum problem handed to a backend: Ω, F(r), boundary data, rhs (docs/theory.md §4)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from workbench.continuum.boundary_data import BoundaryData
from workbench.continuum.fabric import FabricField
from workbench.continuum.stress import stress_from_hessian
from workbench.fields.expressions import ScalarField, symbols
from workbench.geometry.domain import Domain

if TYPE_CHECKING:
    import sympy as sp


@dataclass(frozen=True)
class ExactSolution:
    """A known ψ (manufactured solutions, uniform stress) and the stress it implies."""

    psi: ScalarField   # or any field with the same interface (a numeric Polynomial)

    def __post_init__(self):
        p = self.psi
        object.__setattr__(self, "_hess", (p.diff("x", "x"), p.diff("y", "y"),
                                           p.diff("x", "y")))

    def stress(self, points: np.ndarray) -> np.ndarray:
        """σ (N, 3) [xx, yy, xy] from the exact ∇∇ψ (workbench.continuum.stress)."""
        x, y = points[:, 0], points[:, 1]
        return stress_from_hessian(np.stack([f(x, y) for f in self._hess], axis=1))


def manufactured_rhs(psi: sp.Expr, F: sp.Matrix) -> sp.Expr:
    """f = Δ(F:∇∇ψ) for a symbolic ψ and fabric (eq. eqn!, for verification only); derived
    once per process for each (ψ, F), by content."""
    return _manufactured_rhs(psi, F[0, 0], F[0, 1], F[1, 1])


@lru_cache(maxsize=256)
def _manufactured_rhs(psi: sp.Expr, fxx: sp.Expr, fxy: sp.Expr, fyy: sp.Expr) -> sp.Expr:
    import sympy as sp

    X, Y = symbols()["x"], symbols()["y"]
    F = sp.Matrix([[fxx, fxy], [fxy, fyy]])
    w = (F[0, 0] * sp.diff(psi, X, 2) + 2 * F[0, 1] * sp.diff(psi, X, Y)
         + F[1, 1] * sp.diff(psi, Y, 2))
    return sp.diff(w, X, 2) + sp.diff(w, Y, 2)


@dataclass(frozen=True)
class Problem:
    domain: Domain
    fabric: FabricField
    boundary: BoundaryData
    rhs: ScalarField | None = None
    exact: ExactSolution | None = None
