"""Error against run time of the fd backend on the manufactured solution (aniso-mms).

Run: .venv/bin/pytest -m slow benchmarks -s   (or: .venv/bin/python benchmarks/bench_fd.py)
"""

from __future__ import annotations

import copy
import time
import tomllib
from pathlib import Path

import pytest

from workbench import load_case, run_case

CASE = Path(__file__).resolve().parents[1] / "cases" / "aniso-mms.toml"


def table(hs=(0.1, 0.05, 0.025, 0.0125, 0.00625)) -> list[dict]:
    raw = tomllib.loads(CASE.read_text())
    rows = []
    for h in hs:
        case = copy.deepcopy(raw)
        case["solver"]["h"] = h
        t0 = time.perf_counter()
        res = run_case(load_case(case), write=False)
        total = time.perf_counter() - t0
        rows.append({"h": h, "dofs": res.solution.dofs, "solve_s": res.stages["solve"],
                     "total_s": total, "psi_err": res.errors["psi_l2_rel"],
                     "sigma_err": res.errors["sigma_l2_rel"]})
    return rows


def report(rows) -> str:
    lines = [f"{'h':>8} {'dofs':>8} {'solve s':>9} {'total s':>9} {'psi err':>10} "
             f"{'sigma err':>10}"]
    for r in rows:
        lines.append(f"{r['h']:>8g} {r['dofs']:>8d} {r['solve_s']:>9.3f} {r['total_s']:>9.3f} "
                     f"{r['psi_err']:>10.3e} {r['sigma_err']:>10.3e}")
    return "\n".join(lines)


@pytest.mark.slow
def test_fd_error_versus_time():
    rows = table()
    print("\nfd backend, cases/aniso-mms.toml (2×1 rectangle)\n" + report(rows))
    errs = [r["sigma_err"] for r in rows]
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False))


if __name__ == "__main__":
    print(report(table()))
