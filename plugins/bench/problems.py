"""The manufactured problems of the benchmark: ψ, F and Ω, as case sections and as sympy."""

from __future__ import annotations

from dataclasses import dataclass

PSI = "exp(x + y/2)*sin(2*x + 1/2)*cos(y + 3/10)"


@dataclass(frozen=True)
class BenchProblem:
    """One manufactured problem: Δ(F:∇∇ψ) = f with the clamped data of the exact ψ."""

    name: str
    description: str
    domain: dict
    fabric: dict          # Fxx, Fxy, Fyy expressions in x, y
    constant: bool        # F constant (NGSolve HHJ applies only then)
    square: bool          # the unit square (structured n×n meshes)

    def case(self, backend: str, **solver) -> dict:
        """A case dict for the workbench's own backends."""
        return {"case": {"name": f"bench-{self.name}"}, "domain": self.domain,
                "fabric": {"estimator": "expression", **self.fabric},
                "loading": {"kind": "exact", "psi": PSI},
                "solver": {"backend": backend, **solver}}

    def sympy(self):
        """(ψ, F) as sympy expressions in the workbench's symbols x, y."""
        import sympy as sp

        from workbench.fields.expressions import X, Y

        loc = {"x": X, "y": Y}
        F = sp.Matrix([[sp.sympify(self.fabric["Fxx"], locals=loc),
                        sp.sympify(self.fabric["Fxy"], locals=loc)],
                       [sp.sympify(self.fabric["Fxy"], locals=loc),
                        sp.sympify(self.fabric["Fyy"], locals=loc)]])
        return sp.sympify(PSI, locals=loc), F


SQUARE = {"shape": "rectangle", "bounds": [0.0, 0.0, 1.0, 1.0]}
PROBLEMS = {
    "aniso-square": BenchProblem(
        "aniso-square", "constant anisotropic F = [[1, 0.3], [0.3, 0.5]], unit square",
        SQUARE, {"Fxx": "1", "Fxy": "0.3", "Fyy": "0.5"}, constant=True, square=True),
    "iso-square": BenchProblem(
        "iso-square", "isotropic F = I (the clamped biharmonic), unit square",
        SQUARE, {"Fxx": "1", "Fxy": "0", "Fyy": "1"}, constant=True, square=True),
    "variable-disk": BenchProblem(
        "variable-disk", "variable anisotropic F(x, y) on the unit disk",
        {"shape": "disk", "center": [0.0, 0.0], "radius": 1.0},
        {"Fxx": "1 + 0.4*x**2", "Fxy": "0.2*x*y", "Fyy": "0.6 + 0.3*sin(y)"},
        constant=False, square=False),
}
