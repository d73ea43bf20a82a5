"""Reporter ``html``: index.html in the output folder, and the index page over many runs.

The case page shows the verdict with its basis, the numbers of report.json in tables, the
figures the png reporter drew, and the case file (copied beside it as case.toml). Everything is
in the page or in its folder: it reads offline. :func:`write_folder_index` (behind
``stressgeo report DIR``) builds, from the report.json files under a folder, one page per run
that lacks it and a table of all runs linked to their pages.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from workbench import Reporter, __version__, hookimpl
from workbench.errors import ReportError
from workbench.services.outputs import atomic_write_text

from .html_templates import CASE_PAGE, INDEX_PAGE, STYLE
from .json_report import _clean
from .png_report import FIGURES

SECTION_TITLES = {
    "domain": "domain", "classification": "verdict numbers", "fabric": "fabric",
    "solver": "solver", "errors": "errors against the known solution", "network": "network",
    "validity": "validity of the continuum premises", "coulomb": "Coulomb inequalities",
    "discrete": "grain-scale forces", "comparison": "continuum against grains",
    "boundary_loads": "boundary loads", "figures": "figures", "stages": "seconds per stage",
}
#: sections shown elsewhere on the page (or not numbers)
SKIP = {"stressgeo", "case", "status", "error", "verdict"}
MAX_INLINE = 6


def _env():
    from jinja2 import Environment

    return Environment(autoescape=True, trim_blocks=True, lstrip_blocks=True)


def _fmt(v) -> tuple[str, bool]:
    """A value as table text, and whether it is a number (right-aligned)."""
    if v is None:
        return "—", False
    if isinstance(v, bool):
        return ("yes" if v else "no"), False
    if isinstance(v, int):
        return str(v), True
    if isinstance(v, float):
        if v == 0 or not math.isfinite(v):
            return f"{v:g}", True
        return (f"{v:.4g}" if 1e-3 <= abs(v) < 1e6 else f"{v:.3e}"), True
    if isinstance(v, list):
        if all(isinstance(e, int | float) and not isinstance(e, bool) for e in v):
            if len(v) <= MAX_INLINE:
                return "[" + ", ".join(_fmt(e)[0] for e in v) + "]", True
            return f"{len(v)} values, {_fmt(min(v))[0]} … {_fmt(max(v))[0]}", True
        if all(isinstance(e, str) for e in v):
            return "; ".join(v), False
        return f"{len(v)} entries", False
    return str(v), False


def _row_table(title: str, items: list[dict]) -> dict | None:
    """A list of flat dicts with the same keys as a table."""
    if not items or not all(isinstance(e, dict) for e in items):
        return None
    cols = list(items[0])
    return {"title": title, "columns": cols,
            "rows": [[_fmt(e.get(c))[0] for c in cols] for e in items]}


def _flatten(d: dict, prefix: str, rows: list, tables: list, depth: int = 0) -> None:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and depth < 2:
            _flatten(v, key + ".", rows, tables, depth + 1)
        elif isinstance(v, list) and v and all(isinstance(e, dict) for e in v):
            t = _row_table(key, v)
            if t is not None:
                tables.append(t)
        else:
            text, num = _fmt(v)
            rows.append((key, text, num))


def sections(report: dict) -> list[dict]:
    """The report's sections as key/value rows and tables, in the report's order."""
    out = []
    for name, value in report.items():
        if name in SKIP or not isinstance(value, dict):
            continue
        rows, tables = [], []
        _flatten({k: v for k, v in value.items() if k != "reasons"}, "", rows, tables)
        out.append({"title": SECTION_TITLES.get(name, name.replace("_", " ")), "rows": rows,
                    "tables": tables})
    return out


def case_page(report: dict, folder: Path, figures: list[str], case_text: str | None,
              coming: tuple[str, ...] = ()) -> str:
    """The HTML of a run's page from its report and the figure files beside it (``coming``:
    files the run writes after the page)."""
    cls = report.get("classification") or {}
    files = [f for f in ("report.json", "solution.vtu", "case.toml")
             if (folder / f).exists() or f in coming]
    return _env().from_string(CASE_PAGE).render(
        style=STYLE, name=report.get("case", {}).get("name", folder.name),
        description=report.get("case", {}).get("description"),
        failed=report.get("status") == "failed", error=report.get("error"),
        verdict=report.get("verdict"), reasons=cls.get("reasons", []), files=files,
        figures=[{"name": n, "file": f"{n}.png", "caption": FIGURES[n]} for n in figures],
        sections=sections(report), case_text=case_text, version=__version__)


def _figures_in(folder: Path, names=None) -> list[str]:
    return [n for n in FIGURES if (folder / f"{n}.png").exists() and (names is None or
                                                                     n in names)]


class HTMLReporter(Reporter):
    name = "html"
    requires = {"jinja2": "pip install 'stressgeo[report]'"}
    description = "index.html: verdict and basis, report numbers, figures, case file (offline)"

    @staticmethod
    def index_folder(folder: str | Path) -> Path:
        """The index page over the runs under a folder (see :func:`write_folder_index`)."""
        return write_folder_index(folder)

    def write(self, result, outdir: Path, params) -> list[Path]:
        outdir = Path(outdir)
        written = []
        source = Path(result.case.file)
        if source.is_file():
            case_text = source.read_text(encoding="utf-8")
            written.append(atomic_write_text(outdir / "case.toml", case_text))
        else:   # a case given as a dict (notebook, test): its data, as JSON
            case_text = "# case given as data, not as a file; its contents as JSON:\n" + \
                json.dumps(_clean(result.case.raw), indent=2)
        drawn = {p.stem for p in result.outputs if p.suffix == ".png"}
        report = _clean(result.report())
        # report.json is written last (a failed run always writes it)
        json_too = "json" in result.case.model.output.formats or not result.ok
        page = case_page(report, outdir, _figures_in(outdir, drawn), case_text,
                         ("report.json",) if json_too else ())
        written.append(atomic_write_text(outdir / "index.html", page))
        return written


def _total_seconds(report: dict) -> float | None:
    st = report.get("stages")
    return sum(v for v in st.values() if isinstance(v, int | float)) if st else None


INDEX_COLUMNS = ["case", "status", "verdict", "psi_l2_rel", "sigma_l2_rel",
                 "vs grains (rel. L2)", "unknowns", "seconds"]


def write_folder_index(folder: str | Path) -> Path:
    """index.html over every run under ``folder`` (each a folder with report.json), and a
    page for each run that has none yet. Returns the folder's index.html."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ReportError(f"{folder}: no such folder")
    if (folder / "report.json").is_file():   # one run: its own page is the index
        reports = [folder / "report.json"]
    else:
        reports = sorted(p for p in folder.rglob("report.json") if ".venv" not in p.parts)
    if not reports:
        raise ReportError(f"{folder}: no report.json under this folder (run some cases first)")
    runs = []
    for path in reports:
        run = path.parent
        try:
            report = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:   # JSON errors and undecodable bytes
            raise ReportError(f"{path}: not a readable report.json ({exc})") from None
        if not isinstance(report, dict) or "stressgeo" not in report or not all(
                isinstance(report.get(k) or {}, dict) for k in ("errors", "comparison",
                                                                "solver", "case")):
            raise ReportError(f"{path}: not a stressgeo report.json (expected a table with "
                              "a 'stressgeo' version and its sections as tables)")
        page = run / "index.html"
        if not page.exists() or page.stat().st_mtime < path.stat().st_mtime:
            case = run / "case.toml"
            text = case.read_text(encoding="utf-8") if case.is_file() else None
            atomic_write_text(page, case_page(report, run, _figures_in(run), text))
        errors = report.get("errors") or {}
        comp = report.get("comparison") or {}
        solver = report.get("solver") or {}
        values = [errors.get("psi_l2_rel"), errors.get("sigma_l2_rel"),
                  comp.get("sigma_l2_rel"), solver.get("dofs"), _total_seconds(report)]
        runs.append({"name": report.get("case", {}).get("name", run.name),
                     "link": page.relative_to(folder).as_posix(),
                     "status": report.get("status", "?"),
                     "verdict": report.get("verdict") or "—",
                     "cells": [_fmt(v)[0] for v in values]})
    if reports == [folder / "report.json"]:
        return folder / "index.html"
    html = _env().from_string(INDEX_PAGE).render(
        style=STYLE, title=folder.resolve().name, runs=runs, columns=INDEX_COLUMNS,
        failed=sum(r["status"] == "failed" for r in runs))
    return atomic_write_text(folder / "index.html", html)


@hookimpl
def stressgeo_reporters():
    return [HTMLReporter]
