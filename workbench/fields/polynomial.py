"""Polynomials in x and y evaluated and differentiated in numpy, with the interface of a
ScalarField: the ψ of a uniform stress needs no sympy."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import sympy as sp


class Polynomial:
    """A polynomial Σ a_ij x^i y^j in x and y, evaluated and differentiated in numpy: the
    ψ of uniform stress and the like, with the interface of :class:`ScalarField` and no
    sympy (``expr`` builds the sympy form on request)."""

    def __init__(self, coefficients: dict[tuple[int, int], float]):
        self.coefficients = {k: float(v) for k, v in coefficients.items() if v != 0}

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.zeros(np.broadcast(x, y).shape)
        for (i, j), a in self.coefficients.items():
            out = out + a * x**i * y**j
        return out

    def diff(self, *wrt: str) -> Polynomial:
        c = dict(self.coefficients)
        for w in wrt:
            k = {"x": 0, "y": 1}[w]
            new: dict[tuple[int, int], float] = {}
            for e, a in c.items():
                if e[k]:
                    d = (e[0] - 1, e[1]) if k == 0 else (e[0], e[1] - 1)
                    new[d] = new.get(d, 0.0) + a * e[k]
            c = new
        return Polynomial(c)

    @property
    def is_constant(self) -> bool:
        return all(k == (0, 0) for k in self.coefficients)

    @property
    def expr(self) -> sp.Expr:
        import sympy as sp

        from workbench.fields.expressions import symbols

        x, y = symbols()["x"], symbols()["y"]
        return sp.Add(sp.Integer(0), *[sp.Float(a) * x**i * y**j
                                       for (i, j), a in self.coefficients.items()])
