"""The stability table of the mfem backend (docs/performance.md, benchmarks).

    .venv/bin/python benchmarks/bench_stability.py

Every row of plugins/bench/stability.py including the slow ones (p = 8 on 16 × 16, anisotropy
1e6 at p = 8, loop fabrics at small M); prints the markdown table. As a slow test: every row
that is not allowed to fail solved, with residual ≤ 1e-12, and the scaled loads exact.
"""

from __future__ import annotations

import pytest
from stressgeo_plugins.bench.stability import run_rows, table


def main() -> list[dict]:
    rows = run_rows(slow=True)
    print(table(rows))
    return rows


@pytest.mark.slow
def test_stability_table():
    pytest.importorskip("mfem")
    for r in main():
        if not r["allowed"]:
            assert r["ok"], r
            assert r["residual"] <= 1e-12, r
        if "scale_deviation" in r:
            assert r["scale_deviation"] < 1e-13, r


if __name__ == "__main__":
    main()
