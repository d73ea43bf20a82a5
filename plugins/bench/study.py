"""The benchmark study: every method over resolution (and order), one row per point with the
median of repeated timings, then the Pareto fronts, the observed orders and the comparison of
the mfem front with NGSolve HHJ's. Written as CSV and JSON.

Timing (the same for every method): from the mesh to the solution, split into set-up (mesh,
spaces, forms), assembly, solve (condensation, factorisation, back-substitution and the
residual check) and recovery (σ at the error's quadrature points, or C⁻¹σ̃ for HHJ). The
symbolic set-up of a manufactured problem (the source f = Δ(F:∇∇ψ) derived by sympy, done
once per problem and cacheable by content) is the ``symbolic`` column, outside the front's
time; imports and the error evaluation are excluded everywhere.
"""

from __future__ import annotations

import csv
import json
import platform
import statistics
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .problems import PROBLEMS, BenchProblem

TIME_KEYS = ("setup", "assembly", "solve", "recovery")


@dataclass
class Row:
    problem: str
    method: str
    order: int
    n: int
    dofs: int
    setup: float | None
    assembly: float | None
    solve: float | None
    recovery: float | None
    total: float           # setup + assembly + solve: mesh to solution
    symbolic: float | None
    peak_mb: float | None
    psi_error: float
    sigma_error: float
    repeats: int
    extra: dict = field(default_factory=dict)


def _peak_reset() -> float | None:
    """Reset the kernel's peak-RSS mark (Linux) and return the current RSS in MB."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return _status("VmRSS")
    except OSError:
        return None


def _status(key: str) -> float | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def _workbench_point(problem: BenchProblem, backend: str, order: int, n: int) -> dict:
    """One run of a workbench backend through the public API."""
    from workbench import load_case, run_case

    if backend == "mfem":
        solver = {"h": (1.0 if problem.square else 2.0) / n, "order": order,
                  "structured": problem.square}
    else:
        solver = {"h": 1.0 / n}
    case = load_case(problem.case(backend, **solver))
    res = run_case(case, write=False, cache=False)   # timed: no mesh or factors reused
    if not res.ok:
        raise RuntimeError(f"{problem.name} {backend} p={order} n={n}: {res.error}")
    info = res.solution.info
    t0 = time.perf_counter()
    res.solution.quadrature()
    recovery = time.perf_counter() - t0
    stage = res.stages["solve"]
    if backend == "mfem":
        setup = info["mesh_seconds"] + info["space_seconds"]
        assembly = info["assembly_seconds"]
        split = {"setup": setup, "assembly": assembly, "solve": stage - setup - assembly}
    else:
        split = {"setup": None, "assembly": None, "solve": stage}
    return {"dofs": res.solution.dofs, **split, "recovery": recovery,
            "symbolic": res.stages.get("loads", 0.0) + res.stages.get("problem", 0.0),
            "psi_error": res.errors["psi_l2_rel"], "sigma_error": res.errors["sigma_l2_rel"],
            "extra": {"residual": res.solution.residual}}


def run_point(problem: BenchProblem, method: str, order: int, n: int, repeat: int) -> Row:
    """Median of ``repeat`` timed runs (after one untimed warm-up run) and the peak RSS."""
    if method in ("mfem", "fd"):
        def once():
            return _workbench_point(problem, method, order, n)
    else:
        from . import peers

        psi, F = problem.sympy()
        if method == "ngsolve-hhj":
            def once():
                return peers.ngsolve_hhj(psi, F, n, order)
        elif method == "skfem-argyris":
            def once():
                return peers.skfem_argyris(psi, F, n, disk=not problem.square)
        else:
            raise ValueError(f"unknown method {method!r}")
    base = _peak_reset()
    once()
    peak = _status("VmHWM")
    runs = [once() for _ in range(repeat)]
    med = {k: (statistics.median(r[k] for r in runs) if runs[0][k] is not None else None)
           for k in TIME_KEYS}
    total = statistics.median(sum(r[k] or 0.0 for k in ("setup", "assembly", "solve"))
                              for r in runs)
    last = runs[-1]
    return Row(problem.name, method, order, n, last["dofs"], med["setup"], med["assembly"],
               med["solve"], med["recovery"], total, last.get("symbolic"),
               None if base is None or peak is None else max(peak - base, 0.0),
               last["psi_error"], last["sigma_error"], repeat, last.get("extra", {}))


def plan(quick: bool) -> list[tuple[str, str, int, int]]:
    """(problem, method, order, n) of every point; ``quick`` keeps a small subset."""
    pts: list[tuple[str, str, int, int]] = []
    ns = [2, 4, 8] if quick else [2, 4, 8, 16, 32]
    orders = [2, 4, 6, 8] if quick else list(range(2, 9))
    for name, pr in PROBLEMS.items():
        for p in orders:
            for n in ns:
                if (p + 1) ** 2 * n * n <= (6000 if quick else 60000):
                    pts.append((name, "mfem", p, n))
        if pr.square:
            pts += [(name, "fd", 2, n) for n in ([16, 32] if quick else [16, 32, 64, 128])]
        if pr.constant and pr.square:
            for k in ([2, 4, 6] if quick else range(1, 8)):
                for n in ns:
                    if (k + 2) ** 2 * n * n <= (6000 if quick else 60000):
                        pts.append((name, "ngsolve-hhj", k, n))
        pts += [(name, "skfem-argyris", 5, n) for n in (ns[:3] if quick else ns[:4])]
    return pts


def pareto(rows: Iterable[Row]) -> list[Row]:
    """Points no other point beats in both time and σ error, fastest first."""
    front, best = [], np.inf
    for r in sorted(rows, key=lambda r: (r.total, r.sigma_error)):
        if r.sigma_error < best:
            front.append(r)
            best = r.sigma_error
    return front


def time_to(rows: list[Row], target: float) -> Row | None:
    """The fastest point whose σ error is at most ``target``."""
    ok = [r for r in rows if r.sigma_error <= target]
    return min(ok, key=lambda r: r.total) if ok else None


def observed_orders(rows: list[Row]) -> dict[str, dict[int, float]]:
    """Least-squares slope of log σ error against log h per method and order, over the
    points above the round-off range (σ error > 1e-9)."""
    out: dict[str, dict[int, float]] = {}
    for m in sorted({r.method for r in rows}):
        for p in sorted({r.order for r in rows if r.method == m}):
            pts = [(r.n, r.sigma_error) for r in rows
                   if r.method == m and r.order == p and r.sigma_error > 1e-9]
            if len(pts) >= 2:
                n, e = np.log([q[0] for q in pts]), np.log([q[1] for q in pts])
                out.setdefault(m, {})[p] = float(np.polyfit(n, e, 1)[0] * -1)
    return out


def compare_fronts(rows: list[Row], problem: str = "aniso-square", a: str = "mfem",
                   b: str = "ngsolve-hhj") -> list[dict]:
    """Time to reach σ error 1e-3 … 1e-10 for methods a and b on one problem."""
    ra = [r for r in rows if r.problem == problem and r.method == a]
    rb = [r for r in rows if r.problem == problem and r.method == b]
    out = []
    for k in range(3, 11):
        tgt = 10.0 ** -k
        pa, pb = time_to(ra, tgt), time_to(rb, tgt)
        out.append({"sigma_error": tgt,
                    a: None if pa is None else {"seconds": pa.total, "order": pa.order,
                                                "n": pa.n},
                    b: None if pb is None else {"seconds": pb.total, "order": pb.order,
                                                "n": pb.n},
                    "ratio": None if pa is None or pb is None else pa.total / pb.total})
    return out


def machine() -> dict:
    import os

    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "numpy": np.__version__,
            "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None}


def write(rows: list[Row], outdir: Path) -> dict:
    """rows.csv, bench.json (rows, fronts, orders, front comparison, machine) and summary.md
    (the same as markdown tables)."""
    outdir.mkdir(parents=True, exist_ok=True)
    dicts = [asdict(r) for r in rows]
    with open(outdir / "rows.csv", "w", newline="") as fh:
        cols = [k for k in dicts[0] if k != "extra"]
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(dicts)
    summary = {"machine": machine(), "rows": dicts,
               "fronts": {f"{p}/{m}": [asdict(r) for r in pareto(
                   [r for r in rows if r.problem == p and r.method == m])]
                   for p in sorted({r.problem for r in rows})
                   for m in sorted({r.method for r in rows if r.problem == p})},
               "orders": {p: observed_orders([r for r in rows if r.problem == p])
                          for p in sorted({r.problem for r in rows})},
               "mfem_vs_hhj": compare_fronts(rows)}
    (outdir / "bench.json").write_text(json.dumps(summary, indent=1))
    (outdir / "summary.md").write_text(markdown(json.loads(json.dumps(summary))))
    return summary


def markdown(summary: dict) -> str:
    """The README's tables: σ error → seconds for mfem and HHJ, every method's Pareto front
    per problem, the observed orders and the machine."""
    m = summary["machine"]
    out = [f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy "
           f"{m['numpy']}; load average at the end {m['load_average']}.", "",
           "| σ error | mfem: seconds (p, n) | NGSolve HHJ: seconds (order, n) | ratio |",
           "|---|---|---|---|"]
    for c in summary["mfem_vs_hhj"]:
        def cell(v):
            return "-" if v is None else f"{v['seconds']:.4f} ({v['order']}, {v['n']})"
        ratio = "-" if c["ratio"] is None else f"{c['ratio']:.2f}"
        out.append(f"| {c['sigma_error']:.0e} | {cell(c['mfem'])} | {cell(c['ngsolve-hhj'])} | "
                   f"{ratio} |")
    out += ["", "Pareto fronts (mesh to solution):", "",
            "| problem / method | (p, n): unknowns, seconds, σ error |", "|---|---|"]
    for key, front in summary["fronts"].items():
        pts = "; ".join(f"({r['order']}, {r['n']}): {r['dofs']}, {r['total']:.3g} s, "
                        f"{r['sigma_error']:.1e}" for r in front)
        out.append(f"| {key} | {pts} |")
    out += ["", "Observed orders of the σ error in h (least squares over points with σ error "
            "> 1e-9):", ""]
    for prob, od in summary["orders"].items():
        for meth, o in od.items():
            out.append(f"- {prob}, {meth}: " + ", ".join(f"p = {p}: {v:.2f}"
                                                          for p, v in o.items()))
    return "\n".join(out) + "\n"
