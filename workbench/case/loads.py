"""The case's loads, one class per kind, dispatched in one place.

Each kind gives the continuum its boundary data (docs/theory.md §5), the grain-scale force
solve its loads (§9), and the exact solution when one is known (for error reports).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np

from workbench.errors import CaseError, LoadingError

if TYPE_CHECKING:
    from workbench.case.loader import Case
    from workbench.continuum.boundary_data import BoundaryData
    from workbench.continuum.fabric import FabricField
    from workbench.continuum.problem import ExactSolution
    from workbench.geometry.domain import Domain
    from workbench.plugin.components import Context


class CaseLoads:
    """The loads of a case: what the continuum and the grains are loaded with."""

    #: building the boundary data needs the fabric (so it waits for the fabric stage)
    needs_fabric: ClassVar[bool] = False

    def __init__(self, case: Case, context: Context):
        self.case = case
        self.context = context
        #: numbers about the loads for the report, when the kind has any
        self.summary: dict | None = None

    def boundary(self, domain: Domain, fabric: FabricField | None = None) -> BoundaryData:
        raise NotImplementedError

    def exact(self, domain: Domain, fabric: FabricField) -> ExactSolution | None:
        """The exact solution, when the loads determine one."""
        return None

    def grain_loads(self, domain: Domain) -> dict:
        """The loads as the force solve takes them: ``stress`` or ``tractions``."""
        raise LoadingError(f"{self.case.file}: these loads cannot load the grains")

    def rhs(self, fabric: FabricField, exact: ExactSolution | None):
        """The right-hand side f of Δ(F:∇∇ψ) = f (manufactured solutions only), or None."""
        from workbench.fields.expressions import ScalarField, parse

        loading = self.case.model.loading
        if loading is not None and loading.rhs is not None:
            return ScalarField(parse(loading.rhs))
        return None


class ExactLoads(CaseLoads):
    """kind = "exact": ψ given; boundary data, source and errors from it."""

    def _psi(self):
        from workbench.fields.expressions import ScalarField

        return ScalarField.parse(self.case.model.loading.psi)

    def boundary(self, domain, fabric=None):
        from workbench.continuum.boundary_data import ExactBoundaryData

        return ExactBoundaryData(self._psi())

    def exact(self, domain, fabric):
        from workbench.continuum.problem import ExactSolution

        return ExactSolution(self._psi())

    def rhs(self, fabric, exact):
        from workbench.continuum.problem import manufactured_rhs
        from workbench.fields.expressions import ScalarField

        given = super().rhs(fabric, exact)
        if given is not None:
            return given
        F = fabric.symbolic()
        if F is None:
            raise LoadingError(
                f"{self.case.file}: [loading] rhs: the fabric estimator "
                f"{self.case.model.fabric.estimator!r} has no symbolic form, so the "
                "manufactured right-hand side cannot be derived; give rhs = \"...\"")
        f = manufactured_rhs(exact.psi.expr, F)
        return ScalarField(f) if f != 0 else None


class UniformLoads(CaseLoads):
    """kind = "uniform": a uniform stress applied on the whole boundary."""

    def _stress(self) -> tuple[float, float, float]:
        s = self.case.model.loading.stress
        return s.xx, s.yy, s.xy

    def boundary(self, domain, fabric=None):
        from workbench.continuum.boundary_data import ExactBoundaryData, uniform_stress_psi

        return ExactBoundaryData(uniform_stress_psi(*self._stress()))

    def exact(self, domain, fabric):
        """The uniform stress, when it solves the equation: Δ(F:∇∇ψ) = (ΔF):∇∇ψ for constant
        ∇∇ψ, so only where (ΔF):∇∇ψ = 0 (docs/theory.md §4); otherwise it is the load, not
        the answer, and no error is reported against it."""
        from workbench.continuum.boundary_data import uniform_stress_psi
        from workbench.continuum.problem import ExactSolution
        from workbench.continuum.stress import hessian_matrix_from_stress
        from workbench.continuum.verdict import sample_points

        if self.case.model.loading.rhs is not None:
            return None
        hess = hessian_matrix_from_stress(np.array(self._stress()))
        pts, _ = sample_points(domain, 40)
        fs = fabric.evaluate(pts)
        residual = np.abs(np.einsum("nij,ij->n", fs.lap, hess)).max()
        scale = np.abs(fs.F).max() * np.abs(hess).max() / domain.diameter**2
        if residual <= 1e-10 * scale:
            return ExactSolution(uniform_stress_psi(*self._stress()))
        return None

    def grain_loads(self, domain):
        return {"stress": list(self._stress())}


class TractionLoads(CaseLoads):
    """kind = "traction": tractions from expressions, one table per boundary part."""

    def tractions(self, domain: Domain) -> dict:
        from workbench.case.loader import traction_tables
        from workbench.continuum.boundary_data import ExpressionTraction

        curved, parts = domain.curved_parts, domain.parts
        tables = traction_tables(self.case)
        for part in tables:   # a packing's hull is known only now: its parts checked here
            if part not in parts:
                shown = ", ".join(parts[:8]) + (", ..." if len(parts) > 8 else "")
                raise CaseError(f"unknown boundary part {part!r}; the domain has parts "
                                f"{shown}", file=self.case.file, key=f"loading.{part}")
        return {part: ExpressionTraction(t.tx, t.ty, curved=part in curved)
                for part, t in tables.items()}

    def boundary(self, domain, fabric=None):
        from workbench.continuum.boundary_data import TractionBoundaryData

        return TractionBoundaryData(domain, self.tractions(domain))

    def grain_loads(self, domain):
        return {"tractions": self.tractions(domain)}


class PackingLoads(CaseLoads):
    """kind = "packing": the forces the domain's boundary cuts, coarse-grained."""

    needs_fabric = True

    def boundary(self, domain, fabric=None):
        from workbench.grains.boundary_loads import packing_boundary_data

        data, self.summary = packing_boundary_data(
            self.context.packing, domain, fabric.coarse_graining_scale,
            self.case.model.loading.balance_tol or 0.05)
        return data

    def grain_loads(self, domain):
        raise LoadingError('[discrete] with [loading] kind = "packing" needs the packing\'s '
                           "own forces (use_file = true and a packing with forces)")


class ProbeLoads(CaseLoads):
    """[probe]: a pressure patch on one side and its reaction on the opposite side."""

    def geometry(self, domain: Domain):
        from workbench.case.schema import probe_misfit
        from workbench.continuum import probe

        p = self.case.model.probe
        problem = probe_misfit(p, domain.params["bounds"])
        if problem:
            raise CaseError(problem, file=self.case.file)
        return probe.geometry(domain, p.side, p.width, p.force, p.position)

    def boundary(self, domain, fabric=None):
        from workbench.continuum import probe

        return probe.boundary_data(domain, self.geometry(domain))

    def grain_loads(self, domain):
        from workbench.continuum import probe

        return {"tractions": probe.tractions(domain, self.geometry(domain))}


LOAD_KINDS: dict[str, type[CaseLoads]] = {
    "exact": ExactLoads, "uniform": UniformLoads, "traction": TractionLoads,
    "packing": PackingLoads,
}


def case_loads(case: Case, context: Context) -> CaseLoads | None:
    """The loads of a case ([probe] or [loading]), or None when it has none."""
    if case.model.probe is not None:
        return ProbeLoads(case, context)
    if case.model.loading is None:
        return None
    return LOAD_KINDS[case.model.loading.kind](case, context)
