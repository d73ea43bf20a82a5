"""`stressgeo bench`: run the study, print the tables, write CSV, JSON and the charts."""

from __future__ import annotations

import argparse
import importlib.util
import os
from pathlib import Path

from .measure import (
    Row,
    compare_fronts,
    machine,
    observed_orders,
    plan,
    run_points,
    verdict_line,
    write,
)
from .problems import PROBLEMS

PEER_MODULES = {"ngsolve-hhj": "ngsolve", "skfem-argyris": "skfem"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="out/bench", help="output folder (default out/bench)")
    p.add_argument("--quick", action="store_true", help="a small subset of the points")
    p.add_argument("--repeat", type=int, default=3, help="timed runs per point (median)")
    p.add_argument("--problems", nargs="+", choices=sorted(PROBLEMS), help="default: all")
    p.add_argument("--methods", nargs="+",
                   choices=["mfem", "fd", "ngsolve-hhj", "skfem-argyris"], help="default: all")
    p.add_argument("--orders", nargs="+", type=int, help="only these orders p (default: all)")
    p.add_argument("--sizes", nargs="+", type=int, help="only these n (default: all)")
    p.add_argument("--no-plots", action="store_true", help="skip the charts (no matplotlib)")


def run(args) -> int:
    load_start = os.getloadavg() if hasattr(os, "getloadavg") else None
    points = [pt for pt in plan(args.quick)
              if (args.problems is None or pt[0] in args.problems)
              and (args.methods is None or pt[1] in args.methods)
              and (args.orders is None or pt[1] == "fd" or pt[2] in args.orders)
              and (args.sizes is None or pt[3] in args.sizes)]
    from workbench.errors import StressgeoError

    if args.repeat < 1 or args.repeat > 1000:
        raise StressgeoError(f"bench --repeat {args.repeat}: expected 1 to 1000 timed runs")
    if not points:
        every = plan(args.quick)
        raise StressgeoError(
            "bench: no benchmark point matches the options (orders "
            f"{sorted({o for _, m, o, _ in every if m != 'fd'})}, sizes "
            f"{sorted({n for *_, n in every})}, methods {sorted({m for _, m, _, _ in every})})")
    missing = {m for m, mod in PEER_MODULES.items() if importlib.util.find_spec(mod) is None}
    if missing:
        print(f"note: {', '.join(sorted(missing))} not installed (pip install "
              f"'stressgeo[bench]'); their rows are skipped")
        points = [pt for pt in points if pt[1] not in missing]
    print(f"{len(points)} points: one warm-up run each, then {args.repeat} timed passes over "
          f"all of them (median per point)", flush=True)
    rows: list[Row] = run_points([(PROBLEMS[prob], method, order, n)
                                  for prob, method, order, n in points], args.repeat,
                                 progress=lambda k, m: print(f"  pass {k}/{m}", flush=True))
    print(f"{'problem':<14} {'method':<14} {'p':>2} {'n':>3} {'dofs':>7} {'setup':>7} "
          f"{'asm':>7} {'solve':>7} {'recov':>7} {'total s':>8} {'MB':>6} {'psi err':>9} "
          f"{'sigma err':>9}")
    for r in rows:
        print(f"{r.problem:<14} {r.method:<14} {r.order:>2} {r.n:>3} {r.dofs:>7} "
              f"{_s(r.setup)} {_s(r.assembly)} {_s(r.solve)} {_s(r.recovery)} "
              f"{r.total:>8.4f} {_mb(r.peak_mb)} {r.psi_error:>9.2e} {r.sigma_error:>9.2e}")
    out = Path(args.out)
    write(rows, out, load_start)
    print()
    print("observed orders of the sigma error in h:")
    for prob in sorted({r.problem for r in rows}):
        for m, od in observed_orders([r for r in rows if r.problem == prob]).items():
            print(f"  {prob:<14} {m:<14} " + ", ".join(f"p={p}: {o:.2f}" for p, o in od.items()))
    cmp = compare_fronts(rows)
    if any(c["mfem"] or c["ngsolve-hhj"] for c in cmp):
        print("\ntime to reach a sigma error, aniso-square (mesh to solution):")
        for c in cmp:
            print(f"  {c['sigma_error']:.0e}: mfem {_at(c['mfem'])}   hhj {_at(c['ngsolve-hhj'])}"
                  + (f"   mfem/hhj {c['ratio']:.2f}" if c["ratio"] is not None else "")
                  + (f" (cpu {c['cpu_ratio']:.2f})" if c.get("cpu_ratio") is not None else ""))
        if any(c["ngsolve-hhj"] for c in cmp):
            print(verdict_line(cmp))
            print(verdict_line(cmp, "cpu_ratio"))
    if not args.no_plots:
        from .plots import charts

        for path in charts(rows, out):
            print(f"wrote {path}")
    m = machine()
    print(f"\nmachine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, load average "
          f"{load_start} at the start, {m['load_average']} at the end; wrote "
          f"{out / 'rows.csv'}, {out / 'bench.json'} and {out / 'summary.md'}")
    return 0


def _s(v) -> str:
    return f"{'-':>7}" if v is None else f"{v:>7.4f}"


def _mb(v) -> str:
    return f"{'-':>6}" if v is None else f"{v:>6.0f}"


def _at(c) -> str:
    return "-" if c is None else f"{c['seconds']:.4f} s (p={c['order']}, n={c['n']})"
