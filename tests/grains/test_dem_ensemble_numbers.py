"""The DEM ensemble's table in docs/results.md, re-run (slow).

``studies/dem/make_packings.py out/dem-ensemble`` makes the ten packings of every kind (a
packing already made there is kept: the regeneration of seed 1 byte for byte is checked by
tests/grains/test_dem_ensemble.py), then both ensemble sweeps run with the stage cache off
and every mean the page states (errors, skills, the fabric correction's r and slope, per kind
and load) must be the stated one, each packing's skill against isotropic elasticity too,
against the committed ``studies/comparison/results.json`` (``results.py --ensemble``). A
packing may be missing from a group only where LAMMPS could not make that load state (the
sweep's ``exclude``; its summary.json says why).
About an hour of CPU on a fresh clone (the LAMMPS runs), a few minutes once they exist.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.importers.test_importers import lammps_executable

ROOT = Path(__file__).resolve().parents[2]
STATED = json.loads((ROOT / "studies" / "comparison" / "results.json").read_text())
SWEEPS = {"dem-periodic": "kind", "dem-walled": "kind+state"}
CHECKED = ("grains_sigma_l2_rel", "uniform_sigma_l2_rel", "isotropic_sigma_l2_rel",
           "mean_fabric_sigma_l2_rel", "skill_vs_uniform", "skill_vs_isotropic",
           "skill_vs_mean_fabric", "correction_correlation", "correction_slope")


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _not_made(kind: str, state: str, seed: str) -> bool:
    """Whether LAMMPS could not make this load state (a fragile packing relaxed away from the
    top wall before it: the packing's summary.json says so)."""
    if state == "base":
        return False
    f = ROOT / "out" / "dem-ensemble" / kind / f"seed-{seed}" / "summary.json"
    states = json.loads(f.read_text())["states"]
    return states.get(state.removeprefix("response-"), {}).get("made", True) is False


def test_stated_ensembles_are_complete():
    """Fast: the committed table has both ensembles, at least nine of the ten packings in
    each group compared and none failed, and each mean skill inside its interval."""
    ens = STATED.get("ensembles", {})
    assert set(ens) == set(SWEEPS), "results.py --ensemble was not run for both sweeps"
    for rows in ens.values():
        for r in rows:
            assert r["failed"] == 0 and len(r["seeds"]) >= 9, [r[a] for a in r["axes"]]
            lo, hi = r["skill_vs_isotropic_ci95"]
            assert lo <= r["skill_vs_isotropic"][0] <= hi


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SWEEPS))
def test_ensemble_reproduces_its_stated_table(name, tmp_path, monkeypatch):
    lammps_executable()
    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(tmp_path / "cache"))
    sys.path.insert(0, str(ROOT / "studies" / "dem"))
    make = _module(ROOT / "studies" / "dem" / "make_packings.py", "make_packings_script")
    walled = name == "dem-walled"
    kinds = ",".join(k for k, (w, _) in make.KINDS.items() if w == walled)
    assert make.main([str(ROOT / "out" / "dem-ensemble"), "--kinds", kinds,
                      "--seeds", "1-10"]) == 0

    from workbench.study import run_sweep

    df = run_sweep(ROOT / "cases" / "sweeps" / f"{name}.sweep.toml", out=tmp_path / name,
                   force=True)
    results = _module(ROOT / "studies" / "comparison" / "results.py", "results_script")
    got = results.ensemble(pd.DataFrame(df), SWEEPS[name], "seed")
    stated = STATED["ensembles"][name]
    assert len(got) == len(stated)
    for g, s in zip(got, stated, strict=True):
        assert [g[a] for a in g["axes"]] == [s[a] for a in s["axes"]]
        assert g["seeds"] == s["seeds"] and g["failed"] == 0
        # a packing is missing from a group only where LAMMPS could not make its load state
        missing = sorted(set(map(str, range(1, 11))) - set(g["seeds"]), key=int)
        assert all(_not_made(g["kind"], g.get("state", "base"), seed) for seed in missing), \
            (g["kind"], g.get("state"), missing)
        for col in CHECKED:
            assert g[col][0] == pytest.approx(s[col][0], rel=1e-6, abs=1e-9), (s["axes"], col)
        assert np.ravel(g["per_seed_skill_vs_isotropic"]) == pytest.approx(
            np.ravel(s["per_seed_skill_vs_isotropic"]), rel=1e-6, abs=1e-9)
