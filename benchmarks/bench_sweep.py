"""A 100-case sweep on the local process pool against the same cases run serially.

Cases: the manufactured solution of cases/aniso-mms.toml on the fd backend (h = 0.02, 5 459
unknowns) with Fxx = 1 + a x for 100 values of a. Serial: one after the other in one process
(`workers = 1`); pool: one worker process per core. Each runs in a new process with an empty
output folder and an empty stage cache of its own (so the second cannot read what the first
computed), and includes everything a user waits for (start-up, the pool's workers' imports).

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


def _timed_sweep(spec: dict, workers: int, tmp: Path) -> tuple[float, object]:
    """Seconds and table of the sweep in a new process with its own empty stage cache, so
    neither run reads what the other computed (same start-up and imports for both)."""
    import json
    import pickle
    import subprocess
    import sys

    (tmp / "spec.json").write_text(json.dumps(spec))
    code = ("import json, pickle, sys; from workbench.study import run_sweep; "
            f"spec = json.load(open({str(tmp / 'spec.json')!r})); "
            f"df = run_sweep(spec, out={str(tmp / 'out')!r}, workers={workers}, "
            "summary=False); "
            f"pickle.dump(df, open({str(tmp / 'table.pickle')!r}, 'wb'))")
    env = {**os.environ, "STRESSGEO_CACHE_DIR": str(tmp / "cache")}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], env=env, check=True)
    seconds = time.perf_counter() - t0
    with open(tmp / "table.pickle", "rb") as fh:
        return seconds, pickle.load(fh)


def measure(n: int = 100) -> dict:
    spec = sweep(n)
    workers = os.cpu_count() or 1
    offered_before = machine_speedup(workers)
    times, tables = {}, {}
    for label, w in (("serial", 1), ("pool", workers)):
        with tempfile.TemporaryDirectory() as tmp:
            times[label], tables[label] = _timed_sweep(spec, w, Path(tmp))
    ok = all((df["status"] == "ok").all() for df in tables.values())
    # equal to rounding: the pool's processes may sum in another order (measured: 4e-15 on
    # sigma_l2_rel ≈ 1e-4)
    same = np.allclose(tables["serial"]["sigma_l2_rel"], tables["pool"]["sigma_l2_rel"],
                       rtol=1e-9, atol=0.0)
    offered = 0.5 * (offered_before + machine_speedup(workers))
    return {"cases": n, "workers": workers, "serial_s": times["serial"],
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
    # cases overlap (validation, in the pool too, and the parent's bookkeeping are not cases)
    assert r["concurrency"] > 1.1
    assert r["speedup"] > 0.75 * r["machine_speedup"]  # most of what the cores offered


if __name__ == "__main__":
    print(report(measure()))
