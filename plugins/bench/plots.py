"""Log-log charts of the benchmark (matplotlib off-screen, the project's plotting library):
σ error against seconds and against unknowns, every method's points and its Pareto front
(lines), one picture per problem."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .measure import Row, pareto

COLOURS = {"mfem": "tab:blue", "ngsolve-hhj": "tab:orange", "skfem-argyris": "tab:green",
           "fd": "tab:gray"}


def charts(rows: list[Row], outdir: Path) -> list[Path]:
    from matplotlib.figure import Figure

    written = []
    for prob in sorted({r.problem for r in rows}):
        sel = [r for r in rows if r.problem == prob]
        for xkey, label in (("total", "seconds (mesh to solution)"), ("dofs", "unknowns")):
            fig = Figure(figsize=(7.5, 5.2))
            ax = fig.add_subplot()
            for m in sorted({r.method for r in sel}):
                pts = [r for r in sel if r.method == m]
                x = np.array([getattr(r, xkey) for r in pts], dtype=float)
                y = np.array([r.sigma_error for r in pts])
                c = COLOURS.get(m, "black")
                ok = (x > 0) & (y > 0)
                ax.scatter(x[ok], y[ok], color=c, s=18, label=m)
                front = pareto(pts) if xkey == "total" else _front_by(pts, xkey)
                ax.plot([getattr(r, xkey) for r in front], [r.sigma_error for r in front],
                        color=c, lw=1.5)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(label)
            ax.set_ylabel("σ relative L2 error")
            ax.set_title(f"{prob}: σ error against {'unknowns' if xkey == 'dofs' else 'time'}")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            path = outdir / f"{prob}-error-vs-{'seconds' if xkey == 'total' else 'unknowns'}.png"
            fig.savefig(path, dpi=110)
            written.append(path)
    return written


def _front_by(rows: list[Row], key: str) -> list[Row]:
    front, best = [], np.inf
    for r in sorted(rows, key=lambda r: (getattr(r, key), r.sigma_error)):
        if r.sigma_error < best:
            front.append(r)
            best = r.sigma_error
    return front
