"""Reporter ``html``: index.html in the output folder, and the index page over many runs.

The case page shows the verdict and its reasons, the key numbers as formatted tables
(:mod:`.html_numbers`), the figures the png reporter drew, and the case file (copied beside it
as case.toml); report.json is linked, not printed. Everything is
in the page or in its folder: it reads offline. :func:`write_folder_index` (behind
``stressgeo report DIR``) builds, from the report.json files under a folder, one page per run
that lacks it and a table of all runs linked to their pages.
"""

from __future__ import annotations

import json
from pathlib import Path

from workbench import Reporter, __version__, hookimpl
from workbench.errors import ReportError
from workbench.services.outputs import atomic_write_text

from .html_numbers import fmt, key_sections, verdict_of
from .html_templates import CASE_PAGE, INDEX_PAGE, STYLE
from .json_report import _clean
from .png_report import FIGURES


def _env():
    from jinja2 import Environment

    return Environment(autoescape=True, trim_blocks=True, lstrip_blocks=True)


def case_page(report: dict, folder: Path, figures: list[str], case_text: str | None,
              coming: tuple[str, ...] = ()) -> str:
    """The HTML of a run's page from its report and the figure files beside it (``coming``:
    files the run writes after the page)."""
    files = [f for f in ("report.json", "solution.vtu", "case.toml")
             if (folder / f).exists() or f in coming]
    verdict, reasons, blocks = verdict_of(report)
    case = report.get("case") if isinstance(report.get("case"), dict) else {}
    return _env().from_string(CASE_PAGE).render(
        style=STYLE, name=case.get("name", folder.name), description=case.get("description"),
        failed=report.get("status") == "failed", error=report.get("error"),
        verdict=verdict, reasons=reasons, verdict_blocks=blocks, files=files,
        figures=[{"name": n, "file": f"{n}.png", "caption": FIGURES.get(n, n)}
                 for n in figures],
        sections=key_sections(report), case_text=case_text, version=__version__)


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


INDEX_COLUMNS = ["folder", "case", "status", "verdict", "psi_l2_rel", "sigma_l2_rel",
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
        errors, comp, solver = (report.get(k) if isinstance(report.get(k), dict) else {}
                                for k in ("errors", "comparison", "solver"))
        values = [errors.get("psi_l2_rel"), errors.get("sigma_l2_rel"),
                  comp.get("sigma_l2_rel"), solver.get("dofs"), _total_seconds(report)]
        verdict, _, _ = verdict_of(report)
        runs.append({"name": (report.get("case") or {}).get("name", run.name),
                     "folder": run.relative_to(folder).as_posix(),
                     "link": page.relative_to(folder).as_posix(),
                     "status": report.get("status", "?"),
                     "verdict": verdict or "—",
                     "cells": [fmt(v)[0] for v in values]})
    if reports == [folder / "report.json"]:
        return folder / "index.html"
    html = _env().from_string(INDEX_PAGE).render(
        style=STYLE, title=folder.resolve().name, runs=runs, columns=INDEX_COLUMNS,
        failed=sum(r["status"] == "failed" for r in runs))
    return atomic_write_text(folder / "index.html", html)


@hookimpl
def stressgeo_reporters():
    return [HTMLReporter]
