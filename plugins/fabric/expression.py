"""Fabric estimator ``expression``: F(r) given by formulas, with exact ∇·F and ΔF.

A fabric whose three components are constants is evaluated numerically (∇·F = ΔF = 0), so a
case with a homogeneous fabric does no symbolic work; the sympy form is built on request.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from workbench import (
    Context,
    Expression,
    FabricEstimator,
    FabricField,
    FabricSample,
    Params,
    hookimpl,
)
from workbench.continuum.fabric import symmetric
from workbench.fields.expressions import ScalarField, numeric, parse

if TYPE_CHECKING:
    import sympy as sp

COMPONENTS = {"Fxx": (0, 0), "Fxy": (0, 1), "Fyy": (1, 1)}


class ExpressionParams(Params):
    Fxx: Expression
    Fxy: Expression = 0.0
    Fyy: Expression


class ExpressionFabric(FabricField):
    """F from sympy expressions; derivatives are differentiated symbolically."""

    def __init__(self, fxx: sp.Expr, fxy: sp.Expr, fyy: sp.Expr):
        comps = [ScalarField(e) for e in (fxx, fxy, fyy)]
        self._F = comps
        # (∇·F)_x = ∂x Fxx + ∂y Fxy, (∇·F)_y = ∂x Fxy + ∂y Fyy (derivatives cached by content)
        d = {(k, w): comps[k].diff(*w) for k in range(3) for w in (("x",), ("y",),
                                                                   ("x", "x"), ("y", "y"))}
        self._div = [ScalarField(d[0, ("x",)].expr + d[1, ("y",)].expr),
                     ScalarField(d[1, ("x",)].expr + d[2, ("y",)].expr)]
        self._lap = [ScalarField(d[k, ("x", "x")].expr + d[k, ("y", "y")].expr)
                     for k in range(3)]
        self._grad = [[d[k, (w,)] for k in range(3)] for w in ("x", "y")]

    @property
    def matrix(self) -> sp.Matrix:
        import sympy as sp

        fxx, fxy, fyy = (f.expr for f in self._F)
        return sp.Matrix([[fxx, fxy], [fxy, fyy]])

    def evaluate(self, points: np.ndarray) -> FabricSample:
        x, y = points[:, 0], points[:, 1]
        F = symmetric(*(f(x, y) for f in self._F))
        div = np.stack([f(x, y) for f in self._div], axis=1)
        lap = symmetric(*(f(x, y) for f in self._lap))
        grad = np.stack([symmetric(*(f(x, y) for f in gm)) for gm in self._grad], 1)
        return FabricSample(F, div, lap, grad)

    def symbolic(self) -> sp.Matrix:
        return self.matrix

    def summary(self, points):
        out = super().summary(points)
        out["expressions"] = {k: str(self.matrix[i, j]) for k, (i, j) in COMPONENTS.items()}
        return out


class ConstantFabric(FabricField):
    """A homogeneous fabric: F constant, ∇·F = 0, ΔF = 0 (no symbolic work)."""

    def __init__(self, fxx: float, fxy: float, fyy: float):
        self.F = np.array([[fxx, fxy], [fxy, fyy]], dtype=float)

    def evaluate(self, points: np.ndarray) -> FabricSample:
        n = len(points)
        return FabricSample(np.broadcast_to(self.F, (n, 2, 2)).copy(), np.zeros((n, 2)),
                            np.zeros((n, 2, 2)), np.zeros((n, 2, 2, 2)))

    def symbolic(self) -> sp.Matrix:
        import sympy as sp

        return sp.Matrix(self.F.tolist()).applyfunc(sp.Float)

    def summary(self, points):
        out = super().summary(points)
        out["expressions"] = {k: repr(float(self.F[i, j])) for k, (i, j) in COMPONENTS.items()}
        return out


class ExpressionEstimator(FabricEstimator):
    name = "expression"
    description = "fabric tensor components as expressions in x and y"
    Params = ExpressionParams

    def estimate(self, params: ExpressionParams, context: Context) -> FabricField:
        texts = (params.Fxx, params.Fxy, params.Fyy)
        forms = [numeric(t) for t in texts]
        if all(f.is_constant for f in forms):
            return ConstantFabric(*(f.value for f in forms))
        return ExpressionFabric(*(parse(t) for t in texts))


@hookimpl
def stressgeo_fabric_estimators():
    return [ExpressionEstimator]
