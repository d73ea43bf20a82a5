"""From an imported DEM packing through fabric, domain, solver and checks to the report."""

import copy
import json

import numpy as np
import pytest

from tests.conftest import CASES, read_case
from workbench import load_case, run_case
from workbench.errors import CaseError


def test_imported_dem_packing_runs_to_verdict_and_report(tmp_path):
    res = run_case(CASES / "dem-lammps.toml", out=tmp_path)
    assert res.ok, res.error
    rep = json.loads((tmp_path / "report.json").read_text())
    # a loop fabric Σ t tᵀ of a packing with loops everywhere is definite: elliptic by type
    assert rep["verdict"] == rep["classification"]["type"] == "elliptic"
    net = rep["network"]
    assert net["euler_ok"] and net["N"] == 320
    assert net["N_C"] == net["N_L"] + net["N_RG"]        # periodic in x: a strip
    assert net["z_mean"] == pytest.approx(2 * net["N_C"] / net["N_RG"])
    fab = rep["fabric"]
    assert len(fab["mean"]) == 3 and fab["M"] == 135 and fab["xi_f"] > 0
    v = rep["validity"]
    assert v["sqrtM_over_L"] == pytest.approx(np.sqrt(v["M"]) / v["L"])
    assert rep["coulomb"]["checked"] and rep["coulomb"]["mu"] == 0.5
    assert rep["solver"]["backend"] == "fd" and rep["solver"]["residual"] < 1e-10
    # the domain: bounding box of the force-bearing grains shrunk by the kernel width
    w = fab["coarse_graining_scale"]
    c = res.packing.centers[res.fabric.network.active]
    x0, y0, x1, y1 = rep["domain"]["bounds"]
    assert (x0, y0) == pytest.approx(tuple(c.min(axis=0) + w))
    assert (x1, y1) == pytest.approx(tuple(c.max(axis=0) - w))
    assert (tmp_path / "solution.vtu").exists()
    # the uniform stress is the load here, not the solution (ΔF ≠ 0): no errors against it
    assert "errors" not in rep


def test_hull_region_is_the_shrunk_convex_hull():
    case = copy.deepcopy(read_case("dem-lammps.toml"))
    case["packing"]["atoms"] = str(CASES / case["packing"]["atoms"])
    case["packing"]["contacts"] = str(CASES / case["packing"]["contacts"])
    case["domain"] = {"shape": "packing", "region": "hull", "shrink": 0.5}
    case.pop("solver")
    case.pop("loading")
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    d = res.domain
    assert d.shape == "polygon"
    w = 0.5 * res.fabric.coarse_graining_scale
    c = res.packing.centers[res.fabric.network.active]
    # every vertex lies w inside the hull: its distance to the hull boundary is w
    from scipy.spatial import ConvexHull

    hull = ConvexHull(c)
    eq = hull.equations  # n·x + b ≤ 0 inside, |n| = 1
    v = np.array(d.params["vertices"])
    dist = -(v @ eq[:, :2].T + eq[:, 2])
    assert dist.min(axis=1) == pytest.approx(w, rel=1e-9)


def test_packing_domain_needs_a_packing_and_a_known_region():
    case = {"domain": {"shape": "packing"},
            "fabric": {"estimator": "expression", "Fxx": 1.0, "Fyy": 1.0}}
    with pytest.raises(CaseError, match=r'shape = "packing" needs a \[packing\] section'):
        load_case(case)
    case["domain"] = {"shape": "packing", "region": "blob"}
    case["packing"] = {"source": "synthetic", "size": 200}
    with pytest.raises(CaseError, match=r"\[domain.region\].*'box'|\[domain\] region"):
        load_case(case)
    case["domain"] = {"shape": "packing", "bounds": [0.0, 0.0, 1.0, 1.0]}
    with pytest.raises(CaseError, match=r"takes region, shrink; key\(s\) bounds do not apply"):
        load_case(case)
