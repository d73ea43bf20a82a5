"""The mfem error-per-second front against NGSolve HHJ on the aniso-square problem, and the
accuracy floor (the claims of docs/performance.md, benchmarks).

    .venv/bin/python benchmarks/bench_front.py [--out DIR]

Runs `stressgeo bench` for that problem (mfem p = 2…8 and HHJ orders 1…7 over n = 2…16, median
of 5 timed passes) and prints the time each needs to reach σ errors 1e-3 … 1e-10. As slow
tests: an mfem σ error ≤ 1e-10 somewhere (the floor), and the front: the mfem time at most the
HHJ time (10 % slack for a shared machine) at every σ error 1e-3 … 1e-9.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import pytest

from workbench.cli.main import main as cli


def run(out: str) -> dict:
    cli(["bench", "--problems", "aniso-square", "--methods", "mfem", "ngsolve-hhj",
         "--sizes", "2", "4", "8", "16", "--repeat", "5", "--no-plots", "--out", out])
    return json.loads((Path(out) / "bench.json").read_text())


@pytest.fixture(scope="module")
def summary():
    pytest.importorskip("ngsolve")
    with tempfile.TemporaryDirectory() as tmp:
        yield run(tmp)


@pytest.mark.slow
def test_mfem_floor(summary):
    rows = [r for r in summary["rows"] if r["method"] == "mfem"]
    assert min(r["sigma_error"] for r in rows) <= 1e-10


@pytest.mark.slow
def test_mfem_front_at_or_below_hhj(summary):
    for c in summary["mfem_vs_hhj"]:
        if c["sigma_error"] >= 1e-9:
            assert c["mfem"] is not None, c
            if c["ngsolve-hhj"] is not None:
                assert c["mfem"]["seconds"] <= 1.1 * c["ngsolve-hhj"]["seconds"], c


if __name__ == "__main__":
    run(sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv else "out/bench-front")
