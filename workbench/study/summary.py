"""A sweep's pictures and index page: each numeric column against each numeric axis, and
an html page with the table, the plots and a link to every case's own report.

The plots use matplotlib (Agg, no display; the project's plotting library, the `images`
extra), imported here only. Without it the index says so and lists the table alone.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from workbench.study.sweep import Sweep
from workbench.study.table import RUN_COLUMNS

#: a legend column holds this many lines; every line is named (columns are added)
LEGEND_ROWS = 16


def _numeric(series) -> bool:
    import pandas as pd

    return pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series) \
        and series.notna().any()


def plot_columns(sweep: Sweep, df) -> list[str]:
    """Columns worth a plot: numeric report numbers that vary, and the seconds per case."""
    skip = {"case", *sweep.axes, "attempts", "reused"}
    return [c for c in df.columns
            if c not in skip and _numeric(df[c]) and df[c].nunique(dropna=True) > 1]


def draw_lines(ax, sweep: Sweep, df, axis: str, col: str) -> list[str]:
    """``col`` against ``axis`` on ``ax``, one line per combination of the other axes, each
    in its own colour and named in the legend; returns the names."""
    import matplotlib as mpl

    others = [a for a in sweep.axes if a != axis]
    groups = list(df.groupby(others, sort=False, dropna=False)) if others else [((), df)]
    cmap = mpl.colormaps["tab20" if len(groups) <= 20 else "viridis"]
    labels = []
    for n, (values, part) in enumerate(groups):
        part = part.sort_values(axis)
        values = values if isinstance(values, tuple) else (values,)
        label = ", ".join(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in zip(
            others, values, strict=True)) or col
        colour = cmap(n if len(groups) <= 20 else n / max(len(groups) - 1, 1))
        ax.plot(part[axis], part[col], "o-", ms=4, lw=1, color=colour, label=label)
        labels.append(label)
    ax.set_xlabel(axis)
    ax.set_ylabel(col)
    ax.set_title(f"{sweep.name}: {col}")
    ax.grid(alpha=0.3)
    if others:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                  ncol=-(-len(groups) // LEGEND_ROWS), frameon=False)
    return labels


def write_plots(sweep: Sweep, df, out_dir: Path) -> list[Path]:
    """plots/<column>--<axis>.png: one line per combination of the other axes."""
    from matplotlib.figure import Figure

    plots = out_dir / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    paths = []
    axes = [a for a in sweep.axes if _numeric(df[a])]
    for axis in axes:
        for col in plot_columns(sweep, df):
            fig = Figure(figsize=(8.4, 4.2), dpi=90)
            ax = fig.add_subplot()
            draw_lines(ax, sweep, df, axis, col)
            path = plots / f"{_safe(col)}--{_safe(axis)}.png"
            fig.tight_layout()
            fig.savefig(path)
            paths.append(path)
    return paths


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value))


def case_link(out_dir: Path, case_id: str) -> str | None:
    """The case's html report when the pictures reporter wrote one, else its report.json."""
    for name in ("index.html", "report.json"):
        if (out_dir / "cases" / case_id / name).is_file():
            return f"cases/{case_id}/{name}"
    return None


def _html_table(df, out_dir: Path | None = None) -> str:
    """An html table of a frame; with out_dir, each case linked to its report."""
    cols = [c for c in df.columns if c not in RUN_COLUMNS[2:]]
    # dotted keys may break after each dot, so a wide table's header wraps instead of
    # pushing the page sideways
    head = "".join(f"<th>{html.escape(c).replace('.', '.<wbr>')}</th>" for c in cols)
    body = []
    for row in df.to_dict("records"):
        cells = []
        for c in cols:
            text = _cell(row[c])
            if c == "case" and out_dir and (link := case_link(out_dir, row["case"])):
                text = f'<a href="{html.escape(link)}">{text}</a>'
            cls = ' class="bad"' if c == "status" and row[c] != "ok" else ""
            cells.append(f"<td{cls}>{text}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f'<div class="wide"><table><tr>{head}</tr>\n' + "\n".join(body) + \
        "\n</table></div>"


def write_index(sweep: Sweep, df, out_dir: Path, plots: list[Path], tables: list[Path],
                note: str | None = None, spread=None) -> Path:
    n_ok = int((df["status"] == "ok").sum())
    figs = "\n".join(f'<figure><img src="plots/{html.escape(p.name)}" width="620">'
                     f"<figcaption>{html.escape(p.stem)}</figcaption></figure>" for p in plots)
    files = " ".join(f'<a href="{html.escape(p.name)}">{html.escape(p.name)}</a>'
                     for p in tables)
    axes = "; ".join(f"{html.escape(k)}: {html.escape(', '.join(map(str, v)))}"
                     for k, v in sweep.axes.items())
    over = "" if spread is None else (
        f"<h2>Mean and standard deviation over {html.escape(str(sweep.spread))}</h2>\n"
        + _html_table(spread))
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(sweep.name)}</title>
<style>body{{font-family:sans-serif;margin:1.5em auto;max-width:1400px;padding:0 1em}}
.wide{{max-width:100%;overflow-x:auto}} table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #ccc;padding:2px 5px}} th{{font-weight:normal;background:#f4f4f4;
max-width:9em}} td{{white-space:nowrap;text-align:right}} .bad{{color:#b00}}
figure{{display:inline-block;margin:4px;max-width:100%}} figure img{{max-width:100%}}
figcaption{{font-size:11px}}</style></head><body>
<h1>Sweep {html.escape(sweep.name)}</h1>
<p>{len(df)} cases ({sweep.mode} of {axes}); {n_ok} ok, {len(df) - n_ok} failed or lost.
Tables: {files}. Source: {html.escape(sweep.file)}.</p>
{f"<p>{html.escape(note)}</p>" if note else ""}
{over}
<h2>Every case</h2>
{_html_table(df, out_dir)}
<h2>Each number against each axis</h2>
{figs}
</body></html>
"""
    path = out_dir / "index.html"
    path.write_text(page, encoding="utf-8")
    return path


__all__ = ["write_plots", "write_index", "plot_columns", "case_link"]
