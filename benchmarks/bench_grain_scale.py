"""Benchmark: grain-scale cost from 1e3 to 1e6 grains (docs/performance.md, "Speed").

For synthetic isostatic packings (bounded, 3 Lloyd rounds) of N grains, each size in a fresh
process, prints the seconds (wall and CPU) of: the packing source; the contact network and
its loops; the loop fabric (the smoothed field, M = 40); the loop fabric with ∇·F and ΔF on
10^4 points (a 100 × 100 grid over the middle half of the box); the fabric's correlation
length ξ_f (the report's fabric summary); and the peak memory of the process. The growth
exponent of network + fabric between successive sizes is printed too (1 is linear; N log N
reads about 1.1 over a decade).

Run: .venv/bin/python benchmarks/bench_grain_scale.py [N ...]   (default 1e3 1e4 1e5 1e6)
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import json, resource, sys, time
import numpy as np
from stressgeo_plugins.fabric.loop import loop_field, resolve_width
from stressgeo_plugins.sources.synthetic import make_synthetic
from workbench.grains.coarse_grain import make_kernel
from workbench.grains.network import build_network

out = {}
def timed(name, f):
    t, c = time.perf_counter(), time.process_time()
    v = f()
    out[name] = [time.perf_counter() - t, time.process_time() - c]
    return v

n = int(sys.argv[1])
p = timed("packing", lambda: make_synthetic(size=n, lloyd=3))
net = timed("network", lambda: build_network(p))
def fabric():
    w, M = resolve_width(net, 40.0, None)
    return loop_field(net, make_kernel("gaussian", w), M)
f = timed("fabric", fabric)
b = p.box
g = np.linspace(0.25, 0.75, 100)
X, Y = np.meshgrid(b[0] + g * (b[2] - b[0]), b[1] + g * (b[3] - b[1]))
pts = np.stack([X.ravel(), Y.ravel()], 1)
timed("F on 1e4 points", lambda: f.evaluate(pts))
timed("xi_f", f.xi_f)
out["N"] = p.n_grains
out["N_L"] = net.N_L
out["peak_MiB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""

STEPS = ("packing", "network", "fabric", "F on 1e4 points", "xi_f")


def measure(n: int) -> dict:
    res = subprocess.run([sys.executable, "-c", _CHILD, str(n)], check=True,
                         capture_output=True, text=True, cwd=ROOT)
    return json.loads(res.stdout.strip().splitlines()[-1])


def network_and_fabric(row: dict, clock: int) -> float:
    """Seconds from the packing to the fabric field evaluated: everything but the source."""
    return sum(row[k][clock] for k in STEPS[1:])


def main(sizes) -> list[dict]:
    rows = []
    print(f"{'N':>8} {'loops':>7} | " + " | ".join(f"{s:>15}" for s in STEPS)
          + " | network+fabric | peak MiB   (each: wall s / CPU s)")
    for n in sizes:
        r = measure(n)
        rows.append(r)
        cells = " | ".join(f"{r[s][0]:6.2f} / {r[s][1]:6.2f}" for s in STEPS)
        tot = f"{network_and_fabric(r, 0):6.2f} / {network_and_fabric(r, 1):6.2f}"
        print(f"{r['N']:8d} {r['N_L']:7d} | {cells} | {tot} | {r['peak_MiB']:8.0f}",
              flush=True)
    for a, b in zip(rows, rows[1:], strict=False):
        e = np.log(network_and_fabric(b, 1) / network_and_fabric(a, 1)) / np.log(b["N"] / a["N"])
        print(f"growth of network + fabric CPU from N = {a['N']} to {b['N']}: N^{e:.2f}")
    return rows


if __name__ == "__main__":
    main([int(float(a)) for a in sys.argv[1:]] or [1000, 10_000, 100_000, 1_000_000])


@pytest.mark.slow
def test_grain_scale_claims():
    rows = main([10_000, 100_000, 1_000_000])
    small, mid, big = rows
    # the loop fabric with derivatives on 1e4 points, on a 1e4-grain packing
    assert small["F on 1e4 points"][1] < 0.5
    # 1e6 grains through network and fabric: under 60 s and 8 GB (CPU seconds: on a shared
    # machine wall time measures the other tenants too)
    assert network_and_fabric(big, 1) < 60 and big["peak_MiB"] < 8 * 1024
    # growth no worse than N log N: the fixed costs (1e4 points, a bounded ξ_f sample)
    # make the small sizes look flatter, so compare the two largest against N log N
    ratio = network_and_fabric(big, 1) / network_and_fabric(mid, 1)
    assert ratio < 10 * np.log(big["N"]) / np.log(mid["N"]) * 1.25
