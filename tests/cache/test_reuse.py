"""Meshes and factorisations reused inside the solve: only when every input they depend on is
unchanged, never under --no-cache or outside a run, and with bit-for-bit the same solution as
computing them again."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import scipy.sparse as sps

from workbench import load_case, run_case
from workbench.services import factors
from workbench.services.cache import reuse, stage_cache

FD = {
    "case": {"name": "reuse-fd"},
    "domain": {"shape": "rectangle", "bounds": [0.0, 0.0, 1.5, 1.0]},
    "fabric": {"estimator": "expression", "Fxx": "1.0", "Fxy": "0.2", "Fyy": "0.4"},
    "loading": {"kind": "uniform", "stress": {"xx": 1.0, "yy": 2.0, "xy": 0.3}},
    "solver": {"backend": "fd", "h": 0.1},
    "output": {"formats": ["json"]},
}
MFEM = {
    "case": {"name": "reuse-mfem"},
    "domain": {"shape": "disk", "center": [0.0, 0.0], "radius": 1.0},
    "fabric": {"estimator": "expression", "Fxx": "1 + 0.3*x", "Fxy": "0.1", "Fyy": "0.6"},
    "loading": {"kind": "exact", "psi": "exp(0.5*x)*cos(y)"},
    "solver": {"backend": "mfem", "h": 0.5, "order": 3},
    "output": {"formats": ["json"]},
}


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(tmp_path / "cache"))
    stage_cache.clear(disk=False)
    factors.clear()
    yield
    stage_cache.clear(disk=False)
    factors.clear()


def _with(case: dict, section: str, **values) -> dict:
    out = copy.deepcopy(case)
    out[section].update(values)
    return out


def _run(case: dict, **kw):
    res = run_case(load_case(case), write=False, **kw)
    assert res.ok, res.error
    return res


def test_fd_reuses_the_factors_when_only_the_loads_change(fresh):
    _run(FD)
    changed = _with(FD, "loading", stress={"xx": -3.0, "yy": 0.5, "xy": 1.0})
    again = _run(changed)
    assert "factorisation" in again.extra["reused_stages"]
    fresh_solve = _run(changed, cache=False)
    assert "reused_stages" not in fresh_solve.extra
    np.testing.assert_array_equal(again.solution.quadrature().psi,
                                  fresh_solve.solution.quadrature().psi)
    # a uniform load is solved exactly (ψ quadratic): the reused factors give the new stress
    np.testing.assert_allclose(again.solution.quadrature().stress,
                               np.tile([-3.0, 0.5, 1.0], (len(again.solution.quadrature().psi),
                                                          1)), atol=1e-9)


@pytest.mark.parametrize("section, change", [
    ("fabric", {"Fxy": "0.25"}),          # another matrix
    ("solver", {"h": 0.125}),             # another grid
])
def test_fd_factorises_again_when_the_matrix_changes(fresh, section, change):
    _run(FD)
    again = _run(_with(FD, section, **change))
    assert "factorisation" not in again.extra.get("reused_stages", [])


def test_no_cache_and_direct_calls_reuse_nothing(fresh):
    A = sps.csc_matrix(np.array([[4.0, 1.0], [2.0, 3.0]]))
    assert factors.splu(A) is not factors.splu(A)        # outside a run: factorised each time
    seen = []
    with reuse(lambda stage, where: seen.append((stage, where))):
        lu = factors.splu(A)
        assert factors.splu(A.copy()) is lu              # equal matrix: the same factors
        assert factors.splu(A, permc_spec="NATURAL") is not lu   # other options: not equal
        B = A.copy()
        B[0, 0] = 4.0 + 1e-15
        assert factors.splu(B) is not lu
    assert seen == [("factorisation", "memory")]
    _run(FD, cache=False)
    res = _run(FD, cache=False)
    assert "reused_stages" not in res.extra


def test_mfem_mesh_comes_back_from_disk_and_the_factors_from_memory(fresh):
    pytest.importorskip("mfem")
    pytest.importorskip("gmsh")
    first = _run(MFEM)
    assert "mesh" not in first.extra.get("reused_stages", [])
    stage_cache.clear(disk=False)                        # as in a new process
    changed = _with(MFEM, "loading", psi="x**2*y + sin(x)")
    again = _run(changed)
    assert "mesh" in again.extra["cached_on_disk"]
    if again.solution.info.get("factorisation") == "superlu":   # small systems: dense LU
        assert "factorisation" in again.extra["reused_stages"]
    ref = _run(changed, cache=False)
    np.testing.assert_array_equal(again.solution.psi_coef, ref.solution.psi_coef)
    assert again.errors == ref.errors
    assert again.solution.info["elements"] == ref.solution.info["elements"]
    # a finer mesh is meshed again
    finer = _run(_with(changed, "solver", h=0.3))
    assert "mesh" not in finer.extra.get("reused_stages", [])
    assert finer.solution.info["elements"] > ref.solution.info["elements"]


def test_a_geo_domain_is_not_cached(tmp_path):
    pytest.importorskip("gmsh")
    from stressgeo_plugins.meshing.gmsh_mesh import GmshMesher

    from workbench.geometry.domain import Domain, rectangle

    geo = tmp_path / "d.geo"
    geo.write_text("Point(1) = {0, 0, 0};\n")
    d = rectangle([0.0, 0.0, 1.0, 1.0])
    assert GmshMesher(Domain("file", {"file": str(geo)}, d.loops), 0.5)._cache_key() is None
    a = GmshMesher(d, 0.5)._cache_key()
    assert a == GmshMesher(rectangle([0.0, 0.0, 1.0, 1.0]), 0.5)._cache_key()
    assert a != GmshMesher(d, 0.25)._cache_key()
    assert a != GmshMesher(d, 0.5, structured=True)._cache_key()
    assert a != GmshMesher(rectangle([0.0, 0.0, 1.0, 2.0]), 0.5)._cache_key()


def test_the_factor_store_keeps_its_count_and_memory_budget(fresh, monkeypatch):
    mats = [sps.csc_matrix(np.diag(np.arange(1.0, 4.0) + k)) for k in range(factors.MAX_ENTRIES
                                                                          + 1)]
    with reuse(lambda stage, where: None):
        first = factors.splu(mats[0])
        for A in mats[1:]:
            factors.splu(A)
        assert factors.splu(mats[0]) is not first        # the oldest was dropped
        assert factors.splu(mats[-1]) is factors.splu(mats[-1])
        monkeypatch.setenv("STRESSGEO_FACTOR_CACHE_MB", "1e-9")   # nothing fits
        factors.clear()
        assert factors.splu(mats[1]) is not factors.splu(mats[1])


@pytest.mark.parametrize("name", ["STRESSGEO_FACTOR_CACHE_MB", "STRESSGEO_CACHE_MAX_MB"])
def test_a_bad_budget_in_the_environment_is_one_clear_error(fresh, monkeypatch, capsys,
                                                             tmp_path, name):
    from pathlib import Path

    from workbench.cli.main import main

    monkeypatch.setenv(name, "lots")
    case = Path(__file__).resolve().parents[2] / "cases" / "uniform-compression.toml"
    assert main(["run", str(case), "-q", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"environment variable {name} = 'lots': expected a finite number of" in err
    assert "Traceback" not in err
