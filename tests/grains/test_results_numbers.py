"""The numbers docs/results.md and the README state about grains against the continuum,
re-run (slow): each shipped discrete case and the seed ensemble, checked against the
committed table ``studies/comparison/results.json`` that the page is drawn from (written by
``python studies/comparison/results.py --sweep``).

A case's numbers must be the stated ones: the DEM case's files are committed, and a dense
packing is the same on every machine (tests/grains/test_dense_portable.py), so what is left
between machines is the round-off of the solves (a relative 1e-6 is allowed); each number
must also lie inside its stated 95 % interval. An ensemble mean must equal the stated one to
the same tolerance (its seeds are regenerated the same way).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
STATED = json.loads((ROOT / "studies" / "comparison" / "results.json").read_text())


def _results_module():
    spec = importlib.util.spec_from_file_location(
        "results_script", ROOT / "studies" / "comparison" / "results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _inside(value, ci, what, stated=None):
    assert ci is not None and ci[0] <= value <= ci[1], f"{what}: {value} outside {ci}"
    if stated is not None:
        assert value == pytest.approx(stated, rel=1e-6, abs=1e-9), f"{what}: {value} ≠ {stated}"


def test_results_table_has_every_case_and_interval():
    """Fast: the committed table is complete (every case with its intervals)."""
    mod = _results_module()
    assert set(STATED["cases"]) == set(mod.CASES)
    for name, s in STATED["cases"].items():
        for b in mod.BASES:
            lo, hi = s[f"skill_{b}_ci95"]
            assert lo <= s[f"skill_{b}"] <= hi, name
            want = "beats" if lo > 0 else "loses" if hi < 0 else "not resolved"
            assert s[f"verdict_{b}"] == want, name


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(STATED["cases"]))
def test_case_reproduces_its_stated_numbers(name, tmp_path):
    got = _results_module().run_case(name, tmp_path)
    stated = STATED["cases"][name]
    _inside(got["theory"], stated["theory_ci95"], f"{name} theory error", stated["theory"])
    for b in ("uniform", "isotropic", "mean_fabric"):
        _inside(got[f"skill_{b}"], stated[f"skill_{b}_ci95"], f"{name} skill vs {b}",
                stated[f"skill_{b}"])
    _inside(got["correlation"], stated["correlation_ci95"], f"{name} correlation",
            stated["correlation"])
    _inside(got["slope"], stated["slope_ci95"], f"{name} slope", stated["slope"])
    for key in ("grains", "force_bearing", "contacts"):
        assert got[key] == stated[key], (name, key)
    print(name, {k: got[k] for k in ("theory", "skill_isotropic", "correlation", "slope")})


@pytest.mark.slow
def test_seed_ensemble_reproduces_its_stated_means(tmp_path, monkeypatch):
    """The sweep as on a fresh clone: its own empty stage cache (the stated numbers were made
    so; a run reusing stages stored by an earlier run gave a different slope at M = 200)."""
    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(tmp_path / "cache"))
    if "sweep" not in STATED:
        pytest.fail("studies/comparison/results.json has no sweep: run results.py --sweep")
    got = {r["M"]: r for r in _results_module().run_sweep(tmp_path)}
    for row in STATED["sweep"]:
        for col in ("grains_sigma_l2_rel", "skill_vs_isotropic", "skill_vs_uniform",
                    "correction_slope"):
            m, se = row[col]
            assert abs(got[row["M"]][col][0] - m) <= 3 * se + 1e-12, (row["M"], col)
            assert got[row["M"]][col][0] == pytest.approx(m, rel=1e-6, abs=1e-9), (row["M"], col)
