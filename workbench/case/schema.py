"""The case-file schema: one pydantic model per section, strict types, no unknown keys.

Plugin sections (``[fabric]``, ``[solver]``, ``[packing]``) name a component; their other keys
belong to that component's ``Params`` and are validated by :mod:`workbench.case.loader`.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, PlainValidator, model_validator

from workbench.errors import ExpressionError, abbreviate
from workbench.fields.expressions import check as check_expression
from workbench.geometry.domain import polygon_area
from workbench.geometry.polygons import polygon_problem


def _expression_checker(variables: tuple[str, ...]):
    def check(value: Any) -> str | float:
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise ValueError(f"expected an expression string or a number "
                             f"(got {type(value).__name__} {value!r})")
        try:
            check_expression(value, variables)
        except ExpressionError as exc:
            raise ValueError(str(exc)) from None
        return value
    return check


#: A case-file expression in x and y (a string, or a plain number); parsed, never evaluated.
Expression = Annotated[str | float, PlainValidator(_expression_checker(("x", "y")))]
#: A traction expression: x, y, and on curved boundary parts the polar angle theta.
PolarExpression = Annotated[str | float,
                            PlainValidator(_expression_checker(("x", "y", "theta")))]


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


class PluginSection(BaseModel):
    """A section naming a plugin; its other keys belong to the plugin's Params."""

    model_config = ConfigDict(extra="allow", strict=True, frozen=True, allow_inf_nan=False)

    @property
    def plugin_keys(self) -> dict[str, Any]:
        return dict(self.model_extra or {})


def _plain_name(value: str) -> str:
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,99}", value):
        raise ValueError(f"{abbreviate(repr(value), 40)} is not a plain name: use 1 to 100 "
                         "letters, digits and _ . + - (not starting with . or -), since it "
                         "names the output folder out/<name>")
    return value


class CaseMeta(Section):
    #: names the default output folder out/<name>: a plain name, so it cannot lead outside
    name: Annotated[str, AfterValidator(_plain_name)] = "case"
    description: str = ""


Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
Bounds = Annotated[list[float], Field(min_length=4, max_length=4)]


class DomainSpec(Section):
    shape: Literal["rectangle", "polygon", "disk", "annulus", "file", "packing"]
    bounds: Bounds | None = None
    vertices: list[Pair] | None = None
    center: Pair | None = None
    radius: float | None = Field(default=None, gt=0)
    inner: float | None = Field(default=None, gt=0)
    outer: float | None = Field(default=None, gt=0)
    file: str | None = None
    #: shape = "packing": which region of the packing, shrunk by shrink × the kernel width
    region: Literal["box", "grains", "hull"] | None = None
    shrink: float | None = Field(default=None, ge=0)

    _NEEDS = {"rectangle": ("bounds",), "polygon": ("vertices",), "disk": ("center", "radius"),
              "annulus": ("center", "inner", "outer"), "file": ("file",), "packing": ()}
    _OPTIONAL = {"packing": ("region", "shrink")}

    @model_validator(mode="after")
    def _keys_for_shape(self):
        needed = self._NEEDS[self.shape]
        optional = self._OPTIONAL.get(self.shape, ())
        given = {k for k in ("bounds", "vertices", "center", "radius", "inner", "outer", "file",
                             "region", "shrink")
                 if getattr(self, k) is not None} - set(optional)
        missing = [k for k in needed if k not in given]
        extra = sorted(given - set(needed))
        if missing:
            raise ValueError(f"shape = {self.shape!r} needs key(s) {', '.join(missing)}")
        if extra:
            takes = ", ".join((*needed, *optional)) or "no other keys"
            raise ValueError(f"shape = {self.shape!r} takes {takes}; "
                             f"key(s) {', '.join(extra)} do not apply")
        if self.shape == "rectangle":
            x0, y0, x1, y1 = self.bounds
            if not (x1 > x0 and y1 > y0):
                raise ValueError(f"bounds = {list(self.bounds)} must be [xmin, ymin, xmax, ymax] "
                                 "with xmax > xmin and ymax > ymin")
        if self.shape == "polygon":
            if len(self.vertices) < 3:
                raise ValueError("vertices: a polygon needs at least 3 vertices")
            problem = polygon_problem(self.vertices)
            if problem:
                raise ValueError(f"vertices: {problem}")
            if polygon_area(self.vertices) <= 0:
                raise ValueError("vertices must be listed counter-clockwise")
        if self.shape == "annulus" and not self.inner < self.outer:
            raise ValueError(f"inner = {self.inner} must be smaller than outer = {self.outer}")
        return self


class FabricSpec(PluginSection):
    estimator: str


class SolverSpec(PluginSection):
    backend: str
    #: validation refuses a solve whose estimated unknowns exceed this
    max_unknowns: int = Field(default=2_000_000, gt=0)
    #: seconds meshing (gmsh's 2D mesh of the domain) may take before it is stopped
    mesh_time_limit: float = Field(default=600.0, gt=0)


class PackingSpec(PluginSection):
    source: str


class StressSpec(Section):
    """A uniform stress: every component must be given (none is silently 0)."""

    xx: float
    yy: float
    xy: float


class TractionSpec(Section):
    tx: PolarExpression = 0.0
    ty: PolarExpression = 0.0


class LoadingSpec(BaseModel):
    """Loads. With kind = "traction", every other key is a boundary part's traction table."""

    model_config = ConfigDict(extra="allow", strict=True, frozen=True, allow_inf_nan=False)
    kind: Literal["exact", "uniform", "traction", "packing"]
    psi: Expression | None = None
    #: right-hand side f of Δ(F:∇∇ψ) = f, for manufactured solutions only (physically 0)
    rhs: Expression | None = None
    stress: StressSpec | None = None
    #: kind = "packing": largest balancing correction of the coarse-grained boundary forces,
    #: as a fraction of the total boundary force
    balance_tol: float | None = Field(default=None, gt=0, le=1)

    @model_validator(mode="after")
    def _keys_for_kind(self):
        extra = dict(self.model_extra or {})
        if self.kind == "exact" and self.psi is None:
            raise ValueError('kind = "exact" needs key psi (an expression in x, y)')
        if self.kind != "exact" and self.psi is not None:
            raise ValueError(f'psi applies only to kind = "exact", not {self.kind!r}')
        if self.kind == "uniform" and self.stress is None:
            raise ValueError('kind = "uniform" needs stress = { xx = ..., yy = ..., xy = ... }')
        if self.kind != "uniform" and self.stress is not None:
            raise ValueError(f'stress applies only to kind = "uniform", not {self.kind!r}')
        if self.kind != "packing" and self.balance_tol is not None:
            raise ValueError(f'balance_tol applies only to kind = "packing", not {self.kind!r}')
        if self.kind != "traction" and extra:
            raise ValueError(f"unknown key(s) {', '.join(sorted(extra))}; expected kind, psi, "
                             "rhs, stress (part tables only with kind = \"traction\")")
        return self

    @property
    def tractions(self) -> dict[str, TractionSpec]:
        return {k: v for k, v in (self.model_extra or {}).items()}


class ProbeSpec(Section):
    """Point-load response probe (docs/theory.md §6 level 3) on a rectangular layer."""

    side: Literal["top", "bottom", "left", "right"] = "top"
    width: float = Field(gt=0)
    force: float = Field(default=1.0, gt=0)
    #: patch centre as a fraction of the loaded side (0.5: the middle)
    position: float = Field(default=0.5, gt=0, lt=1)
    #: depths below the loaded side; default 9 depths from 0.1 to 0.5 of the thickness
    depths: list[float] | None = None
    #: points along each depth's stress profile
    profile_points: int = Field(default=801, ge=51, le=100_000)


Medium = Literal["continuum", "grains"]


class PointLoadSpec(ProbeSpec):
    """The point-load behaviour test (docs/theory.md §6), solved apart from the case's loads."""

    #: where to measure it: the continuum solve ([solver]) and/or the grain network's force
    #: solve ([packing]); default: every one the case has
    on: list[Medium] | None = None


class SaintVenantSpec(Section):
    """The Saint-Venant decay test (docs/theory.md §6): a periodic pressure over one side."""

    side: Literal["top", "bottom", "left", "right"] = "top"
    #: whole periods across the loaded side (the wavelength is the side length over this)
    periods: int = Field(default=4, ge=2, le=1000)
    pressure: float = Field(default=1.0, gt=0)
    #: depths below the loaded side; default 12 from 0.1 λ to min(λ, half the thickness)
    depths: list[float] | None = None
    on: list[Medium] | None = None


class FloquetSpec(Section):
    """Floquet–Bloch exponents of a fabric periodic along one axis (docs/theory.md §6): the
    spectrum of ψ = e^{λt} p(s), evidence for the reader beside the verdict."""

    #: the fabric's period along ``axis``
    period: float = Field(gt=0)
    #: the periodic axis; F must not depend on the other coordinate
    axis: Literal["x", "y"] = "x"
    #: Fourier modes of p; the spectrum is computed again with 2N to find the converged ones
    modes: int = Field(default=64, ge=8, le=256)
    #: quasi-momenta θ along the axis, as fractions of 2π/period
    bloch: list[Annotated[float, Field(ge=0, lt=1)]] = Field(default=[0.0], min_length=1,
                                                              max_length=8)
    #: an exponent with |Re λ| ≤ this times |λ| counts as purely oscillatory (propagating)
    oscillatory_tolerance: float = Field(default=1e-6, gt=0, lt=1)


class VerdictSpec(Section):
    #: area fraction of the domain above which the prediction fires
    area_threshold: float = Field(default=0.05, gt=0, lt=1)
    #: length below which the fabric carries no information; default: the estimator's kernel
    #: width (0 for analytic fabrics)
    coarse_graining_scale: float | None = Field(default=None, ge=0)
    #: points of the sampling grid along the longer side of the domain's bounding box
    grid_points: int = Field(default=80, ge=8, le=2000)
    #: F counts as degenerate where |λmin/λmax| is at most this (the type, docs/theory.md §6)
    definite_tolerance: float = Field(default=1e-9, gt=0, lt=1)
    #: per-sample maps of type and prediction in the report (for pictures)
    maps: bool = True
    point_load: PointLoadSpec | None = None
    saint_venant: SaintVenantSpec | None = None
    floquet: FloquetSpec | None = None

    @property
    def behaviour_tests(self) -> dict[str, PointLoadSpec | SaintVenantSpec]:
        return {name: spec for name, spec in (("point_load", self.point_load),
                                              ("saint_venant", self.saint_venant))
                if spec is not None}


class DiscreteSpec(Section):
    """Grain-scale reference solution (docs/theory.md §9) and its comparison with the continuum."""

    #: compare continuum σ with the coarse-grained discrete σ (needs [solver])
    compare: bool = False
    #: use the packing's own forces when it has them
    use_file: bool = True
    #: boundary treatment of the force solve: load windows, or the square normal-only scheme
    boundary: Literal["window", "normal"] = "window"
    #: boundary contacts per load window (boundary = "window")
    load_window: int = Field(default=6, ge=3)
    #: load-window sizes for a window study of the force solve: the theory's error per
    #: window and the grain network's Saint-Venant spread (docs/theory.md §9)
    load_windows: list[Annotated[int, Field(ge=3)]] = []
    #: M values (grains per neighbourhood) for a comparison sweep; each re-estimates the
    #: fabric and re-solves the continuum problem
    M_sweep: list[float] = []
    #: comparison grid: points along the longer side
    compare_points: int = Field(default=40, ge=8, le=400)
    #: block-bootstrap intervals of the comparison (docs/comparison.md): block side in
    #: kernel widths, replicates and the generator's seed
    bootstrap_block: float = Field(default=4.0, gt=0.5, le=50.0)
    bootstrap_replicates: int = Field(default=1000, ge=100, le=20000)
    bootstrap_seed: int = Field(default=0, ge=0)


def probe_misfit(p: ProbeSpec, bounds, section: str = "[probe]") -> str | None:
    """Why the probe (or a point-load test) does not fit the layer with these bounds, or
    None."""
    x0, y0, x1, y1 = bounds
    along, thick = ((x1 - x0, y1 - y0) if p.side in ("top", "bottom") else (y1 - y0, x1 - x0))
    if min(p.position, 1 - p.position) * along < 0.5 * p.width:
        return (f"{section} width = {p.width} at position = {p.position} does not fit on the "
                f"{p.side} side (length {along:g})")
    if p.depths is not None and not all(0 < d < thick for d in p.depths):
        return (f"{section} depths must lie strictly between 0 and the layer thickness "
                f"{thick:g}, got {p.depths}")
    return None


class OutputSpec(PluginSection):
    """[output]: folder and formats; a table [output.<format>] holds that reporter's options."""

    dir: str | None = None
    formats: list[str] = ["json"]


class CaseModel(Section):
    case: CaseMeta = CaseMeta()
    domain: DomainSpec
    fabric: FabricSpec
    loading: LoadingSpec | None = None
    solver: SolverSpec | None = None
    verdict: VerdictSpec = VerdictSpec()
    output: OutputSpec = OutputSpec()
    packing: PackingSpec | None = None
    probe: ProbeSpec | None = None
    discrete: DiscreteSpec | None = None

    @model_validator(mode="after")
    def _solver_needs_loading(self):
        if self.discrete is not None:
            if self.packing is None:
                raise ValueError("[discrete] needs a [packing] section (the grains)")
            if self.discrete.compare and self.solver is None:
                raise ValueError("[discrete] compare = true needs a [solver] section (the "
                                 "continuum stress to compare with)")
            if self.loading is None and self.probe is None:
                raise ValueError("[discrete] needs loads: a [loading] or [probe] section")
            if self.loading is not None and self.loading.kind == "exact":
                raise ValueError('[discrete] needs physical loads (kind = "uniform", '
                                 '"traction" or "packing", or a [probe]), not kind = "exact"')
        if self.domain.shape == "packing" and self.packing is None:
            raise ValueError('[domain] shape = "packing" needs a [packing] section')
        if self.loading is not None and self.loading.kind == "packing" and self.packing is None:
            raise ValueError('[loading] kind = "packing" needs a [packing] section (its '
                             "boundary forces are the load)")
        if self.probe is not None:
            if self.loading is not None:
                raise ValueError("[probe] makes its own loads (a patch and its reaction); "
                                 "remove the [loading] section")
            if self.solver is None:
                raise ValueError("[probe] needs a [solver] section (the response is solved)")
            rectangular = self.domain.shape == "rectangle" or (
                self.domain.shape == "packing" and self.domain.region != "hull")
            if not rectangular:
                raise ValueError(f"[probe] needs a rectangular layer (shape = \"rectangle\", or "
                                 f"\"packing\" with region box or grains), not "
                                 f"{self.domain.shape!r}")
            if self.domain.shape == "rectangle":  # a packing's layer is checked when built
                problem = probe_misfit(self.probe, self.domain.bounds)
                if problem:
                    raise ValueError(problem)
        elif self.solver is not None and self.loading is None \
                and not self.verdict.behaviour_tests:
            raise ValueError("a [solver] section needs a [loading] section (what loads the "
                             "domain) or a behaviour test ([verdict.point_load], "
                             "[verdict.saint_venant])")
        self._check_behaviour()
        return self

    def _check_behaviour(self) -> None:
        """The behaviour tests need a rectangular layer and something to solve on."""
        for name, spec in self.verdict.behaviour_tests.items():
            rectangular = self.domain.shape == "rectangle" or (
                self.domain.shape == "packing" and self.domain.region != "hull")
            if not rectangular:
                raise ValueError(f"[verdict.{name}] needs a rectangular layer (shape = "
                                 f"\"rectangle\", or \"packing\" with region box or grains)")
            media = {"continuum": self.solver is not None, "grains": self.packing is not None}
            for medium in spec.on or []:
                if not media[medium]:
                    need = "[solver]" if medium == "continuum" else "[packing]"
                    raise ValueError(f"[verdict.{name}] on = {medium!r} needs a {need} section")
            if not any(media.values()):
                raise ValueError(f"[verdict.{name}] needs a [solver] section (the continuum "
                                 "solve) or a [packing] section (the grain network's forces)")
            if name == "point_load" and self.domain.shape == "rectangle":
                problem = probe_misfit(spec, self.domain.bounds, f"[verdict.{name}]")
                if problem:
                    raise ValueError(problem)


