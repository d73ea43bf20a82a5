"""The benchmark measurements: every method over resolution (and order), one row per point with the
median of repeated timings, then the Pareto fronts, the observed orders and the comparison of
the mfem front with NGSolve HHJ's. Written as CSV and JSON.

Timing (the same for every method): from the mesh to the solution, split into set-up (mesh,
spaces, forms), assembly, solve (condensation, factorisation, back-substitution and the
residual check) and recovery (σ at the error's quadrature points, or C⁻¹σ̃ for HHJ). The
symbolic set-up of a manufactured problem (the source f = Δ(F:∇∇ψ) derived by sympy, done
once per problem and cacheable by content) is the ``symbolic`` column, outside the front's
time; imports and the error evaluation are excluded everywhere. Every point runs once untimed
first (the warm-up: for mfem it also builds the per-order reference tables, which depend on p
only and are kept for the process), then the timed runs go in passes over all points, so that
on a shared machine every method meets the same load.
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
    cpu: float | None      # process CPU seconds of the same span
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
    res = run_case(case, write=False, cache=False)  # every timed run computes everything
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
            "cpu": info.get("cpu_seconds"),
            "symbolic": res.stages.get("loads", 0.0) + res.stages.get("problem", 0.0),
            "psi_error": res.errors["psi_l2_rel"], "sigma_error": res.errors["sigma_l2_rel"],
            "extra": {"residual": res.solution.residual}}


def _runner(problem: BenchProblem, method: str, order: int, n: int):
    """A function that runs one point once and returns its timings and errors."""
    if method in ("mfem", "fd"):
        return lambda: _workbench_point(problem, method, order, n)
    from . import peers

    psi, F = problem.sympy()
    if method == "ngsolve-hhj":
        return lambda: peers.ngsolve_hhj(psi, F, n, order)
    if method == "skfem-argyris":
        return lambda: peers.skfem_argyris(psi, F, n, disk=not problem.square)
    raise ValueError(f"unknown method {method!r}")


def run_points(points: list[tuple[BenchProblem, str, int, int]], repeat: int,
               progress=None) -> list[Row]:
    """Every point's median of ``repeat`` timed runs after one untimed warm-up run (which
    also gives the peak RSS). The timed runs go in passes over all points, so on a shared
    machine every method meets the same load: a point's samples spread over the whole run
    instead of falling into one stretch of it."""
    once = [_runner(*pt) for pt in points]
    peaks = []
    for f in once:
        base = _peak_reset()
        f()
        peak = _status("VmHWM")
        peaks.append(None if base is None or peak is None else max(peak - base, 0.0))
    runs: list[list[dict]] = [[] for _ in points]
    for k in range(repeat):
        for i, f in enumerate(once):
            runs[i].append(f())
        if progress is not None:
            progress(k + 1, repeat)
    return [_row(pt, r, peak, repeat) for pt, r, peak in zip(points, runs, peaks, strict=True)]


def _row(point, runs: list[dict], peak: float | None, repeat: int) -> Row:
    problem, method, order, n = point
    med = {k: (statistics.median(r[k] for r in runs) if runs[0][k] is not None else None)
           for k in TIME_KEYS}
    total = statistics.median(sum(r[k] or 0.0 for k in ("setup", "assembly", "solve"))
                              for r in runs)
    last = runs[-1]
    cpu = (statistics.median(r["cpu"] for r in runs)
           if all(r.get("cpu") is not None for r in runs) else None)
    return Row(problem.name, method, order, n, last["dofs"], med["setup"], med["assembly"],
               med["solve"], med["recovery"], total, cpu, last.get("symbolic"), peak,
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


def time_to(rows: list[Row], target: float, key: str = "total") -> Row | None:
    """The fastest point (by wall ``total`` or by ``cpu``) whose σ error is at most
    ``target``."""
    ok = [r for r in rows if r.sigma_error <= target and getattr(r, key) is not None]
    return min(ok, key=lambda r: getattr(r, key)) if ok else None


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
                    "ratio": None if pa is None or pb is None else pa.total / pb.total,
                    "cpu_ratio": _cpu_ratio(ra, rb, tgt)})
    return out


def _cpu_ratio(ra: list[Row], rb: list[Row], target: float) -> float | None:
    """The same comparison by process CPU seconds (less sensitive to a shared machine's
    load than wall time)."""
    pa, pb = time_to(ra, target, "cpu"), time_to(rb, target, "cpu")
    return None if pa is None or pb is None else pa.cpu / pb.cpu


def front_verdict(cmp: list[dict], worst: float = 1e-9,
                  key: str = "ratio") -> tuple[bool, list[dict]]:
    """Whether mfem's time (wall: ``ratio``; CPU: ``cpu_ratio``) is at most HHJ's at every σ
    error from 1e-3 to ``worst`` that HHJ reaches, and the comparisons where it is not (mfem
    slower, or not reaching it)."""
    behind = [c for c in cmp if c["sigma_error"] >= worst * (1 - 1e-9)
              and c["ngsolve-hhj"] is not None
              and (c["mfem"] is None or c.get(key) is None or c[key] > 1.0)]
    return not behind, behind


def verdict_line(cmp: list[dict], key: str = "ratio") -> str:
    """One sentence: is the mfem front at or below HHJ's from 1e-3 to 1e-9, and where not."""
    ok, behind = front_verdict(cmp, key=key)
    head = ("mfem at or below HHJ at every sigma error from 1e-3 to 1e-9"
            + (" (CPU seconds)" if key == "cpu_ratio" else ""))
    if ok:
        return f"{head}: yes"
    where = ", ".join(f"{c['sigma_error']:.0e} (" + ("not reached" if c.get(key) is None
                                                      else f"ratio {c[key]:.2f}") + ")"
                      for c in behind)
    return f"{head}: no, behind at {where}"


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


def write(rows: list[Row], outdir: Path, load_start=None) -> dict:
    """rows.csv, bench.json (rows, fronts, orders, front comparison, machine) and summary.md
    (the same as markdown tables)."""
    outdir.mkdir(parents=True, exist_ok=True)
    dicts = [asdict(r) for r in rows]
    with open(outdir / "rows.csv", "w", newline="") as fh:
        cols = [k for k in dicts[0] if k != "extra"]
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(dicts)
    summary = {"machine": {**machine(), "load_average_start": load_start}, "rows": dicts,
               "fronts": {f"{p}/{m}": [asdict(r) for r in pareto(
                   [r for r in rows if r.problem == p and r.method == m])]
                   for p in sorted({r.problem for r in rows})
                   for m in sorted({r.method for r in rows if r.problem == p})},
               "orders": {p: observed_orders([r for r in rows if r.problem == p])
                          for p in sorted({r.problem for r in rows})},
               "mfem_vs_hhj": compare_fronts(rows)}
    summary["mfem_at_or_below_hhj"] = front_verdict(summary["mfem_vs_hhj"])[0]
    summary["mfem_at_or_below_hhj_cpu"] = front_verdict(summary["mfem_vs_hhj"],
                                                        key="cpu_ratio")[0]
    (outdir / "bench.json").write_text(json.dumps(summary, indent=1))
    (outdir / "summary.md").write_text(markdown(json.loads(json.dumps(summary))))
    return summary


def _load(v) -> str:
    return "unknown" if v is None else "(" + ", ".join(f"{x:.1f}" for x in v) + ")"


def markdown(summary: dict) -> str:
    """The README's tables: σ error → seconds for mfem and HHJ, every method's Pareto front
    per problem, the observed orders and the machine."""
    m = summary["machine"]
    out = [f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy "
           f"{m['numpy']}; load average (1, 5, 15 min) at the start "
           f"{_load(m.get('load_average_start'))}, at the end {_load(m['load_average'])}.", "",
           "| σ error | mfem: seconds (p, n) | NGSolve HHJ: seconds (order, n) | mfem / HHJ | "
           "same, CPU seconds |", "|---|---|---|---|---|"]
    for c in summary["mfem_vs_hhj"]:
        def cell(v):
            return "-" if v is None else f"{v['seconds']:.4f} ({v['order']}, {v['n']})"
        ratio = "-" if c["ratio"] is None else f"{c['ratio']:.2f}"
        cpu = "-" if c.get("cpu_ratio") is None else f"{c['cpu_ratio']:.2f}"
        out.append(f"| {c['sigma_error']:.0e} | {cell(c['mfem'])} | {cell(c['ngsolve-hhj'])} | "
                   f"{ratio} | {cpu} |")
    if any(c["ngsolve-hhj"] for c in summary["mfem_vs_hhj"]):
        out += ["", verdict_line(summary["mfem_vs_hhj"]) + ".",
                "", verdict_line(summary["mfem_vs_hhj"], "cpu_ratio") + "."]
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
