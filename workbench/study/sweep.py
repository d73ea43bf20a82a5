"""Sweep files: a base case plus axes, expanded into validated cases.

    [sweep]
    base = "../verdict-stripes.toml"   # or the base case's sections in this file
    mode = "product"                   # product (every combination) | zip (axes side by side)
    "fabric.M" = [10, 20, 40]     # an axis: a dotted case key and its values
    period = [0.5, 1.0, 2.0]           # an axis named in the base case's strings as {period}

Every generated case is validated (schema, plugins, files, load balance) before any runs, so
a bad value fails the sweep at once with the case and the key named. Each case's input hash
(the case's content, files by their bytes) decides on a re-run whether its stored result is
still valid.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError

from workbench.case.loader import load_case
from workbench.case.messages import render
from workbench.case.schema import Section
from workbench.errors import CaseError, StressgeoError
from workbench.services.cache import code_fingerprint, content_key
from workbench.version import __version__


class SweepSettings(Section):
    """The keys of [sweep] that are settings; every other key is an axis."""

    name: str | None = Field(None, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.+-]{0,59}$")
    base: str | None = None
    out: str | None = None
    mode: Literal["product", "zip"] = "product"
    scheduler: str | None = None
    workers: int | None = Field(None, ge=1)
    #: allow more workers than cores (up to OVERSUBSCRIBE × the cores)
    oversubscribe: bool = False
    retries: int = Field(2, ge=0)
    columns: dict[str, str] | list[str] = Field(default_factory=dict)
    #: an axis (the packing seed, say) to average over: spread.csv holds the mean and
    #: standard deviation of every number over it, per value of the other axes
    spread: str | None = None
    #: combinations left out of the product: each table names axes and a value (or a list of
    #: values) of each; a case matching every key of one table is not made
    exclude: list[dict[str, Any]] = Field(default_factory=list)


SETTINGS = set(SweepSettings.model_fields)
#: cases one sweep may have: each is validated before any runs, and each writes a folder
MAX_CASES = 10_000
#: with oversubscribe = true, workers may be at most this many times the cores
OVERSUBSCRIBE = 8


def bounded_workers(workers: int | None, src: str, key: str = "sweep.workers",
                    oversubscribe: bool = False) -> int | None:
    """workers, refused beyond the machine's cores (or OVERSUBSCRIBE × the cores when
    oversubscribe is set): a process per worker is started, so a typo could start a million."""
    if workers is None:
        return None
    cores = os.cpu_count() or 1
    limit = cores * (OVERSUBSCRIBE if oversubscribe else 1)
    label, key = (key.rsplit(".", 1)[-1], key) if "." in key else (key, None)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CaseError(f"{label} = {workers!r}: expected a whole number of at least 1",
                        file=src, key=key)
    if workers > limit:
        how = (f"at most {limit} ({OVERSUBSCRIBE} x the {cores} cores) with oversubscribe"
               if oversubscribe else f"at most the {cores} cores of this machine, or set "
               f"[sweep] oversubscribe = true for up to {OVERSUBSCRIBE * cores}")
        raise CaseError(f"{label} = {workers} starts a process each; use {how}", file=src,
                        key=key)
    return workers
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class CaseJob:
    """One generated case: what a worker needs to run it (plain data, picklable)."""

    id: str
    axes: dict[str, Any]
    raw: dict
    base_dir: str
    out_dir: str
    input_hash: str
    group: str = ""


@dataclass
class Sweep:
    """A validated sweep: its settings and the expanded cases in axis order."""

    name: str
    file: str
    out_dir: Path
    mode: str
    axes: dict[str, list]
    cases: list[CaseJob]
    scheduler: str | None = None
    workers: int | None = None
    oversubscribe: bool = False
    retries: int = 2
    columns: dict[str, str] = field(default_factory=dict)
    spread: str | None = None


def _axis_error(src: str, key: str, message: str) -> CaseError:
    """An error about one axis; its dotted name is quoted as in the file."""
    return CaseError(f'[sweep] "{key}": {message}' if "." in key else message, file=src,
                     key=None if "." in key else f"sweep.{key}")


def _read_toml(path: Path, src: str) -> dict:
    """A sweep or base case file's TOML (read as a case file is: a folder, a device, a
    binary or non-UTF-8 file each named)."""
    from workbench.case.reading import read_case_text

    try:
        return tomllib.loads(read_case_text(path, src))
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"not valid TOML: {exc}", file=src) from None


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else copy.deepcopy(v)
    return out


def _set_dotted(raw: dict, key: str, value: Any) -> None:
    *path, leaf = key.split(".")
    node = raw
    for part in path:
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise KeyError(part)
        node = nxt
    node[leaf] = value


def _strings_using(raw: Any, name: str) -> bool:
    if isinstance(raw, dict):
        return any(_strings_using(v, name) for v in raw.values())
    if isinstance(raw, list):
        return any(_strings_using(v, name) for v in raw)
    return isinstance(raw, str) and "{" + name + "}" in raw


def _substitute(raw: Any, values: dict[str, Any]) -> Any:
    """Replace {name} in every string by the axis value (other braces are left alone)."""
    if not values:
        return raw
    pattern = re.compile(r"\{(" + "|".join(map(re.escape, values)) + r")\}")
    def sub(node):
        if isinstance(node, dict):
            return {k: sub(v) for k, v in node.items()}
        if isinstance(node, list):
            return [sub(v) for v in node]
        if isinstance(node, str):
            return pattern.sub(lambda m: _text(values[m.group(1)]), node)
        return node
    return sub(raw)


def _text(value: Any) -> str:
    return repr(float(value)) if isinstance(value, int | float) and not isinstance(value, bool) \
        else str(value)


def _slug(axes: dict[str, Any]) -> str:
    """A folder name from the axis values: readable for numbers and words, else hashed."""
    parts = []
    for key, value in axes.items():
        # an integer (or a float holding one) names its folder as an integer: seed-1
        text = str(value) if isinstance(value, int) and not isinstance(value, bool) else \
            _text(value).removesuffix(".0") if isinstance(value, float) else _text(value)
        label = key.rsplit(".", 1)[-1]
        if not re.fullmatch(r"[A-Za-z0-9.+-]{1,24}", text):
            text = _digest(text)
        parts.append(f"{label}-{text}")
    return "_".join(parts) or "base"


def case_name(sweep_name: str, case_id: str) -> str:
    """A plain case name (it could name an output folder): the sweep's and the case's."""
    text = f"{sweep_name}_{case_id}"
    return text if len(text) <= 100 else f"{sweep_name[:80]}_{_digest(case_id)}"


def _digest(text: str) -> str:
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def _expand(axes: dict[str, list], mode: str, src: str) -> list[dict[str, Any]]:
    names = list(axes)
    count = max(map(len, axes.values())) if mode == "zip" else \
        math.prod(len(v) for v in axes.values())
    if count > MAX_CASES:   # counted before any is made
        raise CaseError(f"the axes make {count:,} cases, more than the {MAX_CASES:,} a sweep "
                        f"may have ({' x '.join(str(len(v)) for v in axes.values())}); split "
                        "the sweep or use fewer values", file=src, key="sweep")
    if mode == "zip":
        lengths = {k: len(v) for k, v in axes.items()}
        if len(set(lengths.values())) > 1:
            raise CaseError("mode = \"zip\" needs axes of equal length; got "
                            + ", ".join(f"{k!r}: {n}" for k, n in lengths.items()),
                            file=src, key="sweep.mode")
        combos = zip(*axes.values(), strict=True)
    else:
        combos = itertools.product(*axes.values())
    return [dict(zip(names, c, strict=True)) for c in combos]


def _excluder(exclude: list[dict[str, Any]], axes: dict[str, list], src: str):
    """A predicate for the ``exclude`` tables: every key an axis, every value one of its."""
    rules = []
    for k, table in enumerate(exclude):
        rule = {}
        for axis, want in table.items():
            if axis not in axes:
                raise CaseError(f"exclude names {axis!r}, not an axis of this sweep (axes: "
                                f"{', '.join(axes)})", file=src, key=f"sweep.exclude.{k}")
            want = want if isinstance(want, list) else [want]
            odd = [w for w in want if w not in axes[axis]]
            if odd:
                raise CaseError(f"exclude gives {axis} = {odd[0]!r}, not a value of that axis",
                                file=src, key=f"sweep.exclude.{k}.{axis}")
            rule[axis] = want
        rules.append(rule)
    return lambda values: any(all(values[a] in w for a, w in r.items()) for r in rules)


def input_hash(raw: dict, base_dir: Path) -> str:
    """The hash a stored result must match to be reused (case content, files by bytes, and
    the source of the core and the built-in plugins: a record of older code is re-run)."""
    return content_key(f"sweep-case {__version__}", raw, base_dir=base_dir,
                       versions=(code_fingerprint("workbench", "stressgeo_plugins"),))


def load_sweep(data: str | Path | dict, *, out: str | Path | None = None,
               base_dir: str | Path | None = None, validate: bool = True,
               workers: int | None = None) -> Sweep:
    """Read a sweep (TOML path or dict), expand its axes and validate every case (in
    ``workers`` processes: default the sweep's ``workers``, else one per core)."""
    if isinstance(data, dict):
        raw, src = copy.deepcopy(data), "<sweep>"
        here = Path(base_dir or Path.cwd()).resolve()
        stem = "sweep"
    else:
        path = Path(data)
        src = str(path)
        raw, here, stem = _read_toml(path, src), path.resolve().parent, path.stem
        stem = stem.removesuffix(".sweep")
    spec = raw.pop("sweep", None)
    if not isinstance(spec, dict):
        raise CaseError("a sweep file needs a [sweep] table (settings and axes)", file=src,
                        key="sweep")
    try:
        settings = SweepSettings.model_validate({k: v for k, v in spec.items() if k in SETTINGS})
    except ValidationError as exc:
        raise CaseError(render(exc, SweepSettings, ("sweep",))[0], file=src) from None
    axes = {k: v for k, v in spec.items() if k not in SETTINGS}
    mode = settings.mode
    bounded_workers(settings.workers, src, oversubscribe=settings.oversubscribe)
    bounded_workers(workers, src, "--workers", settings.oversubscribe)

    base_raw, case_dir = {}, here
    if settings.base is not None:
        bpath = Path(settings.base)
        bpath = bpath if bpath.is_absolute() else here / bpath
        base_raw = _read_toml(bpath, f"{src}: [sweep] base {settings.base!r}")
        case_dir = bpath.resolve().parent
    base_raw = _merge(base_raw, raw)  # sections in the sweep file override the base file's
    if not base_raw:
        raise CaseError("no base case: give [sweep] base = \"case.toml\" or the case's "
                        "sections in the sweep file", file=src, key="sweep.base")

    if not axes:
        raise CaseError("no axes: add keys such as \"fabric.M\" = [10, 20, 40]",
                        file=src, key="sweep")
    templates = {}
    for key, values in axes.items():
        if not isinstance(values, list) or not values:
            raise _axis_error(src, key, "expected a non-empty list of values")
        if "." not in key:
            if not _NAME.match(key) or not _strings_using(base_raw, key):
                raise CaseError(f"axis {key!r} is neither a case key (section.key) nor used "
                                f"as {{{key}}} in a string of the base case", file=src,
                                key=f"sweep.{key}")
            templates[key] = values
    if settings.spread is not None and settings.spread not in axes:
        raise CaseError(f"spread = {settings.spread!r} is not an axis of this sweep (axes: "
                        f"{', '.join(axes)})", file=src, key="sweep.spread")
    columns = settings.columns
    if isinstance(columns, list):
        columns = {c: c for c in columns}

    name = settings.name or stem
    if out is not None:   # the caller's path: relative to the working directory
        out_dir = Path(out).resolve()
    else:                 # the sweep's own key: relative to its file
        out_dir = Path(settings.out or f"out/{name}")
        out_dir = (out_dir if out_dir.is_absolute() else here / out_dir).resolve()
    formats = base_raw.get("output", {}).get("formats", ["json"])
    cases = []
    seen: set[str] = set()
    excluded = _excluder(settings.exclude, axes, src)
    for values in _expand(axes, mode, src):
        if excluded(values):
            continue
        case_id = _slug(values)
        if case_id in seen:
            raise CaseError(f"two cases would share the folder {case_id!r}: repeated axis "
                            "values", file=src, key="sweep")
        seen.add(case_id)
        craw = copy.deepcopy(_substitute(base_raw, {k: values[k] for k in templates}))
        for key, value in values.items():
            if key in templates:
                continue
            try:
                _set_dotted(craw, key, value)
            except KeyError as exc:
                raise _axis_error(src, key, f"{exc.args[0]!r} is not a table in the base "
                                            "case") from None
        craw.setdefault("case", {})
        craw["case"]["name"] = case_name(name, case_id)
        craw["output"] = {**craw.get("output", {}), "dir": str(out_dir / "cases" / case_id),
                          "formats": list(formats)}
        cases.append(CaseJob(case_id, values, craw, str(case_dir), str(out_dir / "cases" /
                                                                         case_id),
                             input_hash(_without_output_dir(craw), case_dir)))
    sweep = Sweep(name=name, file=src, out_dir=out_dir, mode=mode, axes=axes, cases=cases,
                  scheduler=settings.scheduler, workers=settings.workers,
                  oversubscribe=settings.oversubscribe,
                  retries=settings.retries, columns=columns, spread=settings.spread)
    if validate:
        from workbench.study.folder import check_sweep_dir

        check_sweep_dir(sweep)
        validate_cases(sweep, workers or sweep.workers or os.cpu_count() or 1)
    return sweep


def _without_output_dir(raw: dict) -> dict:
    """The hash ignores where the result goes, so a moved output folder is still valid."""
    out = dict(raw)
    out["output"] = {k: v for k, v in raw.get("output", {}).items() if k != "dir"}
    return out


def validate_cases(sweep: Sweep, workers: int = 1) -> None:
    """Validate every generated case before any runs; the first bad one (in case order) is an
    error that names the sweep file, the case's axis values and the key. With ``workers`` > 1
    the cases are validated in that many processes (a manufactured case's symbolic set-up is
    most of a small case's time, and would otherwise run serially before the pool starts)."""
    jobs = [(job.raw, f"{sweep.file} case {job.id}", job.base_dir) for job in sweep.cases]
    if workers > 1 and len(jobs) > workers:
        workers = min(workers, os.cpu_count() or 1)   # validation is CPU work only
        from concurrent.futures import ProcessPoolExecutor

        from workbench.study.pool import one_blas_thread, pool_context

        with ProcessPoolExecutor(max_workers=workers, mp_context=pool_context(),
                                 initializer=one_blas_thread) as pool:
            problems = list(pool.map(_validation_problem, jobs,
                                     chunksize=max(1, len(jobs) // (4 * workers))))
    else:
        problems = [_validation_problem(job) for job in jobs]
    for problem in problems:
        if problem is not None:
            detail, file, key = problem
            raise CaseError(detail, file=file, key=key)


def _validation_problem(job: tuple[dict, str, str]) -> tuple[str, str | None, str | None] | None:
    """None if the case is valid, else the CaseError's (message, file, key): plain values,
    so that a worker process hands them back whatever the exception class."""
    from workbench.run.validate import validate_case

    raw, where, base_dir = job
    try:
        validate_case(load_case(raw, file=where, base_dir=base_dir),
                      refuse_ill_posed=False)   # the run refuses it, with the verdict
    except CaseError as exc:
        return exc.detail, exc.file, exc.key
    except StressgeoError as exc:  # unbalanced loads and the like: say which case
        return str(exc), where, None
    return None


def case_record_path(job: CaseJob) -> Path:
    """<sweep folder>/records/<case>.json: beside, not inside, the case's output folder,
    which a run replaces whole."""
    return Path(job.out_dir).parent.parent / "records" / f"{job.id}.json"


def stored_record(job: CaseJob) -> dict | None:
    """The stored result of a case whose inputs are unchanged, else None."""
    path = case_record_path(job)
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return rec if rec.get("input_hash") == job.input_hash else None
