"""Case files: TOML in, a validated :class:`Case` out, or one precise error.

Everything is checked before anything runs: unknown keys, wrong types, unknown plugin names
(the message lists the available ones), expressions that are not arithmetic, loads named for
boundary parts the domain does not have. Plugin keys live in the plugin's own section
(``[fabric]`` for the estimator, ``[solver]`` for the backend, ``[packing]`` for the source) and
are validated by the plugin's ``Params`` schema.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from workbench.case import messages
from workbench.case.reading import read_case_text
from workbench.case.schema import CaseModel, PluginSection, TractionSpec
from workbench.errors import CaseError, abbreviate
from workbench.fields.expressions import uses as expression_uses
from workbench.geometry import domain as domains
from workbench.plugin.registry import KIND_TITLES, Registry, default_registry


@dataclass
class Case:
    """A validated case: the sections, the plugins' validated parameters, where it came from."""

    model: CaseModel
    file: str
    base_dir: Path
    params: dict[str, Any] = field(default_factory=dict)  # section name -> plugin Params
    raw: dict = field(default_factory=dict)
    registry: Registry | None = field(default=None, repr=False)
    _file_domain: domains.Domain | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        return self.model.case.name

    def output_dir(self, override: str | Path | None = None) -> Path:
        if override is not None:
            return Path(override)
        d = self.model.output.dir or f"out/{self.name}"
        p = Path(d)
        return p if p.is_absolute() else self.base_dir / p

    def domain(self) -> domains.Domain:
        d = self.model.domain
        if d.shape == "rectangle":
            return domains.rectangle(d.bounds)
        if d.shape == "polygon":
            return domains.polygon(d.vertices)
        if d.shape == "disk":
            return domains.disk(d.center, d.radius)
        if d.shape == "annulus":
            return domains.annulus(d.center, d.inner, d.outer)
        if d.shape == "packing":
            raise CaseError("the domain of a packing is known only once the packing and its "
                            "fabric are loaded (the pipeline builds it)", file=self.file,
                            key="domain.shape")
        path = Path(d.file)
        if self._file_domain is None:
            path = path if path.is_absolute() else self.base_dir / path
            try:
                self._file_domain = read_domain_file(path,
                                                     self.registry or default_registry())
            except CaseError as exc:
                raise CaseError(exc.detail, file=self.file, key=exc.key) from None
        return self._file_domain


def read_domain_file(path: Path, registry: Registry) -> domains.Domain:
    """The domain in a file, read by the installed domain reader that takes its ending."""
    if path.is_dir():
        raise CaseError(f"domain file {str(path)!r} is a folder, expected a mesh file or a "
                        "gmsh script", key="domain.file")
    if path.exists() and not path.is_file():
        raise CaseError(f"domain file {str(path)!r} is not a regular file (a device or a "
                        "pipe)", key="domain.file")
    if not path.is_file():
        raise CaseError(f"domain file {str(path)!r} does not exist", key="domain.file")
    suffix = path.suffix.lower()
    readers = [e.component for e in registry.entries["domain"].values()
               if suffix in e.component.suffixes]
    if not readers:
        known = sorted({s for e in registry.entries["domain"].values()
                        for s in e.component.suffixes})
        raise CaseError(f"no installed domain reader takes {suffix or 'extension-less'} files "
                        f"({str(path)!r}); readers take {', '.join(known) or 'nothing'}",
                        key="domain.file")
    _check_requirements(readers[0], "domain.file", None)
    return readers[0]().read(path)


def _check_requirements(comp, key: str, source: str) -> None:
    missing = comp.missing_requirements()
    if missing:
        pkgs = ", ".join(m for m, _ in missing)
        hints = "; ".join(sorted({h for _, h in missing}))
        raise CaseError(f"{KIND_TITLES[comp.kind]} {comp.name!r} needs the Python package(s) "
                        f"{pkgs}, which are not installed ({hints})", file=source, key=key)


def _validate_plugin(registry: Registry, kind: str, section: str, spec: PluginSection,
                     selector: str, source: str) -> tuple[type, Any]:
    name = getattr(spec, selector)
    try:
        comp = registry.get(kind, name)
    except KeyError:
        raise CaseError(f"unknown {KIND_TITLES[kind]} {name!r}; available: "
                        f"{', '.join(registry.names(kind)) or 'none'}",
                        file=source, key=f"{section}.{selector}") from None
    _check_requirements(comp, f"{section}.{selector}", source)
    try:
        params = comp.Params.model_validate(spec.plugin_keys)
    except ValidationError as exc:
        msg, key = messages.render(exc, comp.Params, (section,))
        allowed = [selector, *comp.Params.model_fields]
        if "unknown key" in msg and "expected one of" not in msg:
            msg += f"; {KIND_TITLES[kind]} {name!r} takes {', '.join(allowed)}"
        raise CaseError(f"{msg} ({KIND_TITLES[kind]} {name!r})", file=source) from None
    return comp, params


def load_case(data: str | Path | dict, *, file: str | None = None,
              registry: Registry | None = None, base_dir: str | Path | None = None) -> Case:
    """Read and validate a case from a TOML file path or from a dict (notebooks, tests).

    Relative paths in the case are relative to the case file's folder, or for a dict to
    ``base_dir`` (default: the current folder)."""
    registry = registry or default_registry()
    if isinstance(data, dict):
        raw, src, base = data, file or "<case>", Path(base_dir or Path.cwd()).resolve()
    else:
        path = Path(data)
        src = file or str(path)
        text = read_case_text(path, src)
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"not valid TOML: {abbreviate(str(exc), 200)}",
                            file=src) from None
        base = path.resolve().parent
    try:
        model = CaseModel.model_validate(raw)
    except ValidationError as exc:
        msg, _ = messages.render(exc, CaseModel)
        raise CaseError(msg, file=src) from None

    case = Case(model=model, file=src, base_dir=base, raw=raw, registry=registry)
    comp, params = _validate_plugin(registry, "fabric", "fabric", model.fabric, "estimator", src)
    case.params["fabric"] = params
    if model.solver is not None:
        comp, params = _validate_plugin(registry, "backend", "solver", model.solver, "backend",
                                        src)
        solved_shape = model.domain.shape
        if solved_shape == "packing":
            solved_shape = "polygon" if model.domain.region == "hull" else "rectangle"
        if solved_shape not in comp.shapes:
            raise CaseError(f"backend {comp.name!r} cannot solve on shape = "
                            f"{solved_shape!r} (it supports {', '.join(comp.shapes)})",
                            file=src, key="solver.backend")
        case.params["solver"] = params
    if model.packing is not None:
        comp, params = _validate_plugin(registry, "packing", "packing", model.packing, "source",
                                        src)
        case.params["packing"] = params
    for fmt in model.output.formats:
        entry = registry.entry("reporter", fmt)
        if entry is None:
            raise CaseError(f"unknown output format {fmt!r}; available: "
                            f"{', '.join(registry.names('reporter'))}",
                            file=src, key="output.formats")
        _check_requirements(entry.component, "output.formats", src)
    _validate_output_options(case, registry)
    _validate_tractions(case)
    return case


def _validate_output_options(case: Case, registry: Registry) -> None:
    """Each [output.<format>] table against that reporter's Params (case.params["output.png"])."""
    out = case.model.output
    for fmt, table in out.plugin_keys.items():
        key = f"output.{fmt}"
        if fmt not in out.formats:
            raise CaseError(f"options for {fmt!r}, which is not in output.formats "
                            f"({', '.join(out.formats)}); add it there or remove the table",
                            file=case.file, key=key)
        if not isinstance(table, dict):
            raise CaseError(f"expected a table of {fmt} options, got {table!r}",
                            file=case.file, key=key)
        try:
            case.params[key] = registry.get("reporter", fmt).Params.model_validate(table)
        except ValidationError as exc:
            msg, _ = messages.render(exc, registry.get("reporter", fmt).Params, ("output", fmt))
            raise CaseError(f"{msg} (reporter {fmt!r})", file=case.file) from None


def _validate_tractions(case: Case) -> None:
    loading = case.model.loading
    if loading is None or loading.kind != "traction":
        return
    if case.model.domain.shape == "packing":
        region = case.model.domain.region or "box"
        parts = ["bottom", "right", "top", "left"] if region != "hull" else None
    else:
        parts = case.domain().parts
    for part, table in loading.tractions.items():
        if parts is not None and part not in parts:
            raise CaseError(f"unknown boundary part {part!r}; the {case.model.domain.shape} has "
                            f"parts {', '.join(parts)}", file=case.file,
                            key=f"loading.{part}")
        if not isinstance(table, dict):
            raise CaseError(f"expected a table with tx and ty, got {table!r}",
                            file=case.file, key=f"loading.{part}")
        try:
            spec = TractionSpec.model_validate(table)
        except ValidationError as exc:
            msg, _ = messages.render(exc, TractionSpec, ("loading", part))
            raise CaseError(msg, file=case.file) from None
        curved = parts is not None and case.model.domain.shape != "packing" and \
            part in case.domain().curved_parts
        for key in ("tx", "ty"):
            uses_theta = expression_uses(getattr(spec, key), "theta")
            if uses_theta and not curved:
                raise CaseError(f"theta (the polar angle) applies only to curved boundary "
                                f"parts; {part!r} is straight", file=case.file,
                                key=f"loading.{part}.{key}")


def traction_tables(case: Case) -> dict[str, TractionSpec]:
    """The validated traction table of each loaded boundary part."""
    loading = case.model.loading
    return {p: TractionSpec.model_validate(t) for p, t in loading.tractions.items()}
