"""A 100-case sweep on the local process pool against the same cases run serially.

Cases: the manufactured solution of cases/aniso-mms.toml on the fd backend (h = 0.02, 5 459
unknowns) with Fxx = 1 + a x for 100 values of a. Serial: one after the other in this
process (`workers = 1`); pool: one worker process per core. Both start from an empty folder
and include everything a user waits for (the pool's start and its workers' imports).

The speed-up a pool can show depends on the cores free at that moment: with the kernel's
autogroup scheduling, one terminal session gets one share of a saturated machine however many
processes it runs. So the benchmark also measures what the machine offers right then: a fixed
pure-Python workload in 1 and in `workers` processes (`machine_speedup`), and asserts that
the sweep reaches most of it.

Run: .venv/bin/pytest -m slow benchmarks/bench_sweep.py -s   (or: .venv/bin/python
benchmarks/bench_sweep.py)
"""

from __future__ import annotations

import os
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from workbench.study import run_sweep

CASE = Path(__file__).resolve().parents[1] / "cases" / "aniso-mms.toml"


def sweep(n: int = 100, h: float = 0.02) -> dict:
    raw = tomllib.loads(CASE.read_text())
    raw.pop("case")
    raw["fabric"]["Fxx"] = "1 + {a}*x"
    raw["solver"]["h"] = h
    raw["output"] = {"formats": ["json"]}
    return {"sweep": {"a": [round(float(a), 6) for a in np.linspace(0.0, 0.4, n)]}, **raw}


def _burn(n: int) -> int:
    return sum(i * i for i in range(n))


def machine_speedup(workers: int, n: int = 3_000_000, rounds: int = 4) -> float:
    """Throughput of `workers` busy processes over one, on this machine now."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers) as pool:
        list(pool.map(_burn, [1000] * workers))  # started
        t0 = time.perf_counter()
        for _ in range(rounds):
            _burn(n)
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        list(pool.map(_burn, [n] * (rounds * workers)))
        many = time.perf_counter() - t0
    return workers * one / many


def measure(n: int = 100) -> dict:
    spec = sweep(n)
    offered_before = machine_speedup(os.cpu_count() or 1)
    times, tables = {}, {}
    for label, workers in (("serial", 1), ("pool", os.cpu_count() or 1)):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            tables[label] = run_sweep(spec, out=tmp, workers=workers, summary=False)
            times[label] = time.perf_counter() - t0
    ok = all((df["status"] == "ok").all() for df in tables.values())
    # equal to rounding: a case run in the pool (its stages read from the on-disk cache the
    # serial run filled) can differ from its serial run in the last digits (measured: 4e-15
    # on sigma_l2_rel ≈ 1e-4)
    same = np.allclose(tables["serial"]["sigma_l2_rel"], tables["pool"]["sigma_l2_rel"],
                       rtol=1e-9, atol=0.0)
    offered = 0.5 * (offered_before + machine_speedup(os.cpu_count() or 1))
    return {"cases": n, "workers": os.cpu_count() or 1, "serial_s": times["serial"],
            "pool_s": times["pool"], "speedup": times["serial"] / times["pool"],
            "machine_speedup": offered,
            "concurrency": float(tables["pool"]["seconds"].sum() / times["pool"]),
            "case_s": float(tables["serial"]["seconds"].mean()), "ok": ok, "same": same}


def report(r: dict) -> str:
    return (f"{r['cases']} cases: serial {r['serial_s']:.1f} s, pool of {r['workers']} "
            f"workers {r['pool_s']:.1f} s, speed-up {r['speedup']:.2f}x; the machine offered "
            f"{r['machine_speedup']:.2f}x; cases in flight on average {r['concurrency']:.2f} "
            f"(mean serial case {r['case_s']:.2f} s; all ok: {r['ok']}; equal tables: "
            f"{r['same']})")


@pytest.mark.slow
def test_sweep_pool_speedup():
    r = measure()
    print("\n" + report(r))
    assert r["ok"] and r["same"]
    assert r["concurrency"] > 0.9 * r["workers"]  # every worker busy throughout
    assert r["speedup"] > 0.75 * r["machine_speedup"]  # most of what the cores offered


if __name__ == "__main__":
    print(report(measure()))
