"""`stressgeo bench`: the peers converge at their theoretical rates on the manufactured
problem, the CLI writes a CSV whose rows are the planned points, and the Pareto front it
reports is the non-dominated set of those rows (recomputed here from the CSV)."""

import csv
import json

import numpy as np
import pytest
from stressgeo_plugins.bench.problems import PROBLEMS

from workbench.cli.main import main


def _rate(e1, e2):
    return float(np.log2(e1 / e2))


def test_hhj_rate_is_order_plus_one():
    pytest.importorskip("ngsolve")
    from stressgeo_plugins.bench.peers import ngsolve_hhj

    psi, F = PROBLEMS["aniso-square"].sympy()
    e = [ngsolve_hhj(psi, F, n, 2)["sigma_error"] for n in (4, 8)]
    assert 2.6 < _rate(*e) < 3.4          # HHJ of order k: σ error O(h^{k+1})


def test_argyris_rate_is_four():
    pytest.importorskip("skfem")
    from stressgeo_plugins.bench.peers import skfem_argyris

    psi, F = PROBLEMS["aniso-square"].sympy()
    e = [skfem_argyris(psi, F, n)["sigma_error"] for n in (4, 8)]
    assert 3.6 < _rate(*e) < 4.4          # quintic C¹ element: ∇∇ψ error O(h⁴)


def test_bench_cli_tables_and_front(tmp_path):
    pytest.importorskip("mfem")
    out = tmp_path / "bench"
    code = main(["bench", "--quick", "--repeat", "1", "--problems", "iso-square",
                 "--methods", "mfem", "fd", "--orders", "4", "--sizes", "2", "4", "8", "16",
                 "--no-plots", "--out", str(out)])
    assert code == 0
    with open(out / "rows.csv") as fh:
        rows = list(csv.DictReader(fh))
    got = sorted((r["method"], int(r["order"]), int(r["n"])) for r in rows)
    assert got == [("fd", 2, 16), ("mfem", 4, 2), ("mfem", 4, 4), ("mfem", 4, 8)]
    for r in rows:
        t = [float(r[k]) for k in ("setup", "assembly", "solve") if r[k]]
        assert float(r["total"]) == pytest.approx(sum(t), rel=1e-9, abs=1e-12)
    # mfem p = 4 on 2, 4, 8 squares: σ error O(h^{p-1})
    e = {int(r["n"]): float(r["sigma_error"]) for r in rows
         if r["method"] == "mfem" and r["order"] == "4"}
    assert 2.6 < _rate(e[4], e[8]) < 3.4
    summary = json.loads((out / "bench.json").read_text())
    front = summary["fronts"]["iso-square/mfem"]
    pts = [(float(r["total"]), float(r["sigma_error"])) for r in rows if r["method"] == "mfem"]
    nondominated = {p for p in pts if not any(q[0] <= p[0] and q[1] < p[1] for q in pts)}
    assert {(f["total"], f["sigma_error"]) for f in front} == nondominated


def test_front_verdict_names_where_mfem_is_behind():
    from stressgeo_plugins.bench.measure import front_verdict, verdict_line

    def c(err, a, b):
        return {"sigma_error": err, "mfem": None if a is None else {"seconds": a},
                "ngsolve-hhj": None if b is None else {"seconds": b},
                "ratio": None if a is None or b is None else a / b}

    ok = [c(1e-3, 1.0, 2.0), c(1e-9, 2.0, 2.0), c(1e-10, 9.0, 1.0)]   # 1e-10 is beyond 1e-9
    assert front_verdict(ok) == (True, [])
    assert verdict_line(ok).endswith(": yes")
    bad = [c(1e-3, 1.0, 2.0), c(1e-6, 3.0, 2.0), c(1e-8, None, 1.0), c(1e-9, 1.0, None)]
    good, behind = front_verdict(bad)
    assert not good and [b["sigma_error"] for b in behind] == [1e-6, 1e-8]
    assert "1e-06 (ratio 1.50)" in verdict_line(bad) and "1e-08 (not reached)" in verdict_line(bad)
    for x in bad:  # by CPU seconds mfem is ahead wherever both reach the error
        x["cpu_ratio"] = None if x["ratio"] is None else 0.5
    assert [b["sigma_error"] for b in front_verdict(bad, key="cpu_ratio")[1]] == [1e-8]
