"""Validation beyond the schema, before anything runs: one function for `stressgeo check`,
`stressgeo run` and `run_case`, so that a case `check` accepts does not fail in `run` for a
reason that could have been seen."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from workbench.case import values
from workbench.case.loader import Case, traction_tables
from workbench.errors import CaseError, StressgeoError, abbreviate
from workbench.fields.expressions import parse, symbolic_budget, symbols
from workbench.plugin.capabilities import FileSource
from workbench.plugin.registry import Registry, default_registry
from workbench.run import stages
from workbench.services.outputs import check_output_dir
from workbench.services.sizes import check_packing_size, check_solve_size, estimate_unknowns

if TYPE_CHECKING:
    from workbench.continuum.fabric import FabricField
    from workbench.continuum.verdict import Classification


class RunStages(Protocol):
    """What validation asks of the run it precedes (the Runner provides it), so that the
    fabric and the verdict are computed once and the formula checks are cached."""

    def fabric(self) -> FabricField: ...

    def verdict(self, domain, fabric) -> Classification: ...

    def cached(self, name: str, sections: tuple, make, kinds: tuple = ()): ...


def validate_case(case: Case, registry: Registry | None = None, *,
                  out: str | Path | None = None, write: bool = True,
                  run: RunStages | None = None, refuse_ill_posed: bool = True) -> None:
    """Raise the first problem found as a StressgeoError naming the file and the key.

    With write (a run that writes files, and `stressgeo check`), the output folder (out, or
    the case's [output] dir) is checked too. An analytic fabric is estimated and classified
    here (by the fabric and verdict stages of ``run``, the run this validation precedes, so
    that each is computed once), and with refuse_ill_posed a solve on a fabric that is not
    definite everywhere is refused with the message the run gives (a run refuses it itself,
    after reporting the verdict)."""
    from workbench.services.cache import check_environment

    check_environment()   # the budgets a run reads from the environment
    registry = registry or default_registry()
    try:
        _validate(case, registry, out, write, run, refuse_ill_posed)
    except StressgeoError as exc:
        if isinstance(exc, CaseError) or case.file in str(exc):
            raise
        try:  # name the case file in every message
            named = type(exc)(f"{case.file}: {exc}")
        except TypeError:  # pragma: no cover - an error class with another signature
            raise exc from None
        raise named from exc


def _validate(case: Case, registry: Registry, out, write: bool, run: RunStages | None,
              refuse_ill_posed: bool) -> None:
    if write:
        check_output_dir(case.output_dir(out), "--out" if out is not None else "[output] dir")
    _fabric_inputs(case, registry)
    _packing_files(case, registry)
    budget = f"{case.file}: the case's expressions"
    domain = _domain(case)   # under the meshing time limit, not the symbolic budget
    with symbolic_budget(budget):
        if domain is not None:
            _solve_size(case, registry, domain)
            fabric = _fabric_values(case, registry, domain, run)
    classification = None
    if domain is not None and fabric is not None:   # numeric work: outside the budget
        classification = run.verdict(domain, fabric) if run else \
            stages.checked_verdict(case, fabric, domain)
        if case.model.verdict.floquet is not None:
            stages.check_floquet_fabric(case, fabric, domain)
    if domain is not None:
        with symbolic_budget(budget):
            _load_values_once(case, domain, fabric, run)
    _packing_size(case, registry)
    _loads_balance(case, registry)
    if domain is not None and case.model.verdict.saint_venant is not None \
            and case.model.solver is not None:
        from workbench.continuum.behaviour import saint_venant_geometry

        saint_venant_geometry(domain, case.model.verdict.saint_venant, case.params["solver"],
                              file=case.file)
    if refuse_ill_posed and classification is not None and case.model.solver is not None:
        stages.refuse_ill_posed(case, classification)


def _domain(case: Case):
    """The domain (file domains read here, so their errors come before anything runs),
    with a finite, non-degenerate size."""
    if case.model.domain.shape == "packing":
        return None
    from workbench.case.schema import SolverSpec
    from workbench.services.sizes import mesh_time_limit

    solver = case.model.solver
    limit = solver.mesh_time_limit if solver is not None else \
        SolverSpec.model_fields["mesh_time_limit"].default
    with mesh_time_limit(limit, case.file):   # a .geo domain is meshed along its curves
        domain = case.domain()
    x0, y0, x1, y1 = domain.bbox
    if not (np.isfinite([x0, y0, x1, y1]).all() and np.isfinite(domain.diameter)
            and domain.diameter > 0 and min(x1 - x0, y1 - y0) > 1e-150):
        raise CaseError(f"the domain's extent [{x0:g}, {y0:g}] to [{x1:g}, {y1:g}] is not a "
                        "usable finite size", file=case.file, key="domain.shape")
    return domain


def _solve_size(case: Case, registry: Registry, domain) -> None:
    """h finer than the domain, and unknowns and memory within the limits."""
    if case.model.solver is None:
        return
    params = case.params["solver"]
    h = getattr(params, "h", None)
    x0, y0, x1, y1 = domain.bbox
    side = min(x1 - x0, y1 - y0)
    if isinstance(h, float) and h >= side:
        raise CaseError(f"h = {h:g} is coarser than the domain (its shorter side is "
                        f"{side:.4g}); use h < {side:.4g}, a few times smaller",
                        file=case.file, key="solver.h")
    backend = registry.get("backend", case.model.solver.backend)()
    check_solve_size(estimate_unknowns(backend, domain, params), case.model.solver.max_unknowns,
                     case.file)


def _packing_size(case: Case, registry: Registry) -> None:
    spec = case.model.packing
    if spec is not None:
        check_packing_size(registry.get("packing", spec.source)(), case.params["packing"],
                           case.file)


def _sample_points(domain) -> tuple[np.ndarray, np.ndarray]:
    inside, boundary = values.check_points(domain)
    return inside, np.concatenate([inside, boundary])


def _fabric_values(case: Case, registry: Registry, domain, run: RunStages | None):
    """An analytic fabric's formulas finite, real and smooth on the domain's sample points;
    the fabric they give (None for a packing's fabric, estimated by the run)."""
    if case.model.packing is not None:
        return None
    inside, everywhere = _sample_points(domain)
    params = case.params["fabric"]
    for key, text in values.expression_keys(params).items():
        values.check_formula(text, ("x", "y"), everywhere, f"fabric.{key}", case.file)
        values.check_no_pole(text, inside, f"fabric.{key}", case.file)
        values.check_smooth(text, everywhere, f"fabric.{key}", case.file)
    if run is not None:
        return run.fabric()
    from workbench.plugin.components import Context

    return stages.estimate_fabric(case, registry, Context(case.base_dir))


def _load_values_once(case: Case, domain, fabric, run: RunStages | None) -> None:
    """_load_values; in a cached run not repeated for sections and code that passed before
    (a stage of the run's cache: the symbolic derivatives are the costly part)."""
    if run is None:
        _load_values(case, domain, fabric)
        return
    run.cached("validation", ("packing", "fabric", "domain", "loading", "probe"),
               lambda: _load_values(case, domain, fabric) or True, kinds=("fabric",))


def _load_values(case: Case, domain, fabric) -> None:
    """Every formula of the loads finite and real on the domain's sample points."""
    inside, everywhere = _sample_points(domain)
    loading = case.model.loading
    if loading is None:
        return
    if loading.kind == "exact":   # symbolic work: psi's derivatives
        import sympy as sp

        values.check_formula(loading.psi, ("x", "y"), everywhere, "loading.psi", case.file)
        values.check_no_pole(loading.psi, inside, "loading.psi", case.file)
        values.check_smooth(loading.psi, everywhere, "loading.psi", case.file)
        psi = parse(loading.psi)
        for wrt in ("x", "y", "xx", "xy", "yy"):
            d = sp.diff(psi, *[symbols()[c] for c in wrt])
            values.check_formula(d, ("x", "y"), everywhere, "loading.psi", case.file,
                                 what=f"the derivative psi_{wrt} = {abbreviate(str(d), 40)!r}")
    if loading.rhs is not None:
        values.check_formula(loading.rhs, ("x", "y"), everywhere, "loading.rhs", case.file)
        values.check_no_pole(loading.rhs, inside, "loading.rhs", case.file)
    elif loading.kind == "exact" and fabric is not None and fabric.symbolic() is not None:
        from workbench.continuum.problem import manufactured_rhs

        f = manufactured_rhs(parse(loading.psi), fabric.symbolic())
        values.check_formula(f, ("x", "y"), inside, "loading.psi", case.file,
                             what="the right-hand side derived from psi and the fabric")
    if loading.kind == "traction":
        for part, table in traction_tables(case).items():
            values.check_traction(table.tx, table.ty, domain, part, case.file)


def _fabric_inputs(case: Case, registry: Registry) -> None:
    est = registry.get("fabric", case.model.fabric.estimator)
    if est.needs_packing and case.model.packing is None:
        raise CaseError(f"fabric estimator {est.name!r} measures the fabric of a packing: "
                        "add a [packing] section", file=case.file, key="fabric.estimator")


def _packing_files(case: Case, registry: Registry) -> None:
    spec = case.model.packing
    if spec is None:
        return
    comp = registry.get("packing", spec.source)
    if not isinstance(comp, FileSource):
        return
    params = case.params["packing"]
    for key in (comp.file_key, comp.contacts_key):
        value = getattr(params, key, None) if key else None
        if isinstance(value, str):
            path = Path(value) if Path(value).is_absolute() else case.base_dir / value
            if path.is_dir():
                raise CaseError(f"{str(path)!r} is a folder, expected a packing file",
                                file=case.file, key=f"packing.{key}")
            if path.exists() and not path.is_file():
                raise CaseError(f"{str(path)!r} is not a regular file (a device or a pipe), "
                                "expected a packing file", file=case.file, key=f"packing.{key}")
            if not path.is_file():
                raise CaseError(f"no such file {str(path)!r}", file=case.file,
                                key=f"packing.{key}")
    from workbench.plugin.components import Context

    stages.load_packing(case, registry, Context(case.base_dir))   # the files' content


def _loads_balance(case: Case, registry: Registry) -> None:
    """Expression tractions must be in equilibrium (docs/theory.md §5): integrate them."""
    loading = case.model.loading
    if loading is None or loading.kind != "traction" or case.model.domain.shape == "packing":
        return
    from workbench.case.loads import case_loads
    from workbench.plugin.components import Context

    case_loads(case, Context(case.base_dir)).boundary(case.domain())
