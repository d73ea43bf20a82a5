"""[discrete] end to end: grain forces, discrete Airy function, comparison with the continuum."""

import numpy as np
import pytest

from tests.conftest import CASES, read_case
from workbench import load_case, run_case
from workbench.errors import CaseError


@pytest.fixture(scope="module")
def uniaxial():
    """The isostatic synthetic packing (outside the premises, kept for the window study)."""
    res = run_case(load_case(read_case("discrete-windows-synthetic.toml")), write=False)
    assert res.ok, res.error
    return res.report()


def test_isostatic_forces_balance_and_airy_is_single_valued(uniaxial):
    d = uniaxial["discrete"]
    assert d["isostatic"] and d["residual"] < 1e-10 and d["psi_mismatch"] < 1e-10
    assert d["newton_equations"] == d["contact_unknowns"]  # isostatic: the count is square
    # global balance of the boundary loads, to round-off against a total load of order 60
    assert np.abs(d["net_boundary_force"]).max() < 1e-9
    assert abs(d["net_boundary_moment"]) < 1e-7
    # Love–Weber mean stress: the applied uniaxial compression
    np.testing.assert_allclose(d["mean_stress"], [0.0, 1.0, 0.0], atol=0.02)


def test_comparison_numbers_are_reported(uniaxial):
    c = uniaxial["comparison"]
    assert c["sigma_l2_rel"] > 0 and {"xx", "yy", "xy"} <= c.keys()
    bands = c["by_distance_from_boundary"]
    assert sum(b["points"] for b in bands) == c["points"]
    # untreated, the truncated grain average falls off near the boundary; treated alike, not
    raw = c["untreated"]["by_distance_from_boundary"]
    assert raw[0]["sigma_l2_rel"] > 1.5 * raw[-1]["sigma_l2_rel"]
    assert bands[0]["sigma_l2_rel"] < 1.3 * bands[-1]["sigma_l2_rel"]
    assert_three_baselines(c)
    # under a uniform load any constant fabric gives the uniform stress: the isotropic and
    # mean-fabric baselines coincide with the uniform one (to the solver's accuracy)
    b = c["baselines"]
    assert b["isotropic"]["sigma_l2_rel"] == pytest.approx(b["uniform"]["sigma_l2_rel"], abs=1e-3)
    assert b["mean_fabric"]["sigma_l2_rel"] == pytest.approx(b["uniform"]["sigma_l2_rel"],
                                                             abs=1e-3)
    assert b["uniform"]["stress"] == pytest.approx([0.0, 1.0, 0.0], abs=1e-3)
    # the window study: every window reported, the smallest as the reference
    w = c["windows"]
    assert w["windows"] == [3, 6, 12, 24]
    assert len(w["spread_by_distance_from_boundary"]) == len(bands)
    assert [s["M"] for s in c["sweep"]] == [125.0, 500.0]
    assert all(s["kernel_width"] > 0 for s in c["sweep"])
    # kernel width grows like √M (M = φ_n A_eff, A_eff ∝ w²)
    w = {s["M"]: s["kernel_width"] for s in c["sweep"]}
    assert w[500.0] / w[125.0] == pytest.approx(2.0, rel=1e-9)


def assert_three_baselines(c):
    """Skills against the three baselines, overall, per component and for every band."""
    assert set(c["baselines"]) == {"uniform", "isotropic", "mean_fabric"}
    for b in c["baselines"].values():
        s = b["skill"]
        assert {"sigma_l2_rel", "xx", "yy", "xy"} <= s.keys()
        assert len(s["by_distance_from_boundary"]) == len(c["by_distance_from_boundary"])
        assert s["sigma_l2_rel"] == pytest.approx(1 - c["sigma_l2_rel"] / b["sigma_l2_rel"])


def _small_dense(name: str, size, **packing) -> dict:
    case = read_case(name)
    case["packing"].update(size=size, **packing)
    case["fabric"]["M"] = 100.0
    case["discrete"].pop("M_sweep", None)
    case.pop("output")
    return case


def test_uniaxial_case_on_the_dense_packing():
    """discrete-uniaxial (dense packing, σ = [0.25, 1, 0] through the walls) at 20 × 20: the
    grains carry exactly the applied stress (Love–Weber mean over the box), every force is
    compressive and inside the Coulomb cone, z is near isostatic, and the comparison reports
    skills against the three baselines."""
    res = run_case(load_case(_small_dense("discrete-uniaxial.toml", [20.0, 20.0])), write=False)
    assert res.ok, res.error
    rep = res.report()
    d = rep["discrete"]
    assert d["method"] == "from file" and d["residual"] < 1e-8 and d["psi_mismatch"] < 1e-8
    assert d["tensile_fraction"] == 0.0 and d["coulomb_fraction"] == 0.0
    # the box holds exactly the applied stress (tests/grains/test_dense_premises.py); the reported
    # mean divides by the network's area, a few % smaller than the box's
    np.testing.assert_allclose(d["mean_stress"], [0.25, 1.0, 0.0], atol=0.05)
    assert 3.0 <= rep["network"]["z_mean"] < 3.4
    assert_three_baselines(rep["comparison"])


def test_point_load_case_runs_end_to_end():
    """discrete-point-load (dense packing, confinement 0.5 and a patch force 10) on a 40-wide
    layer: the patch's force spread over the layer adds 10 / 40 to the mean σ_yy."""
    case = _small_dense("discrete-point-load.toml", [40.0, 16.0])
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    rep = res.report()
    assert rep["discrete"]["residual"] < 1e-8 and rep["discrete"]["psi_mismatch"] < 1e-8
    assert rep["discrete"]["tensile_fraction"] == 0.0
    # (the reported mean divides by the network's area, a few % smaller than the box's)
    np.testing.assert_allclose(rep["discrete"]["mean_stress"], [0.5, 0.5 + 10 / 40, 0.0],
                               atol=0.05)
    assert rep["comparison"]["sigma_l2_rel"] is not None
    assert_three_baselines(rep["comparison"])


@pytest.mark.parametrize("edit, fragment", [
    ({"packing": None}, "[discrete] needs a [packing] section"),
    ({"solver": None}, "compare = true needs a [solver]"),
    ({"loading": {"kind": "exact", "psi": "x*y"}}, "needs physical loads"),
    ({"discrete": {"boundary": "sideways"}}, "[discrete] boundary"),
])
def test_discrete_case_errors(edit, fragment):
    case = read_case("discrete-windows-synthetic.toml")
    for k, v in edit.items():
        if v is None:
            case.pop(k)
        elif k == "discrete":
            case[k] = {**case[k], **v}
        else:
            case[k] = v
    with pytest.raises(CaseError) as info:
        load_case(case)
    assert fragment in str(info.value)


def test_dem_packing_with_its_own_forces_against_the_continuum():
    """The LAMMPS packing jammed at P = 5 (periodic, no gravity): its own forces are
    balanced, its Love–Weber stress is LAMMPS's own pressure tensor (pxx 5.0990,
    pyy 4.9010, from LAMMPS's virial, tests/data/lammps-periodic/README.txt), and the
    continuum solve loaded by the forces its boundary cuts tracks the coarse-grained DEM
    stress."""
    case = read_case("discrete-dem.toml")
    res = run_case(load_case(case, base_dir=CASES), write=False)
    assert res.ok, res.error
    rep = res.report()
    d = rep["discrete"]
    assert d["method"] == "from file" and d["residual"] < 1e-7 and d["psi_mismatch"] < 1e-6
    assert d["tensile_fraction"] == 0.0          # DEM contacts only push
    np.testing.assert_allclose(d["mean_stress"][:2], [5.0990, 4.9010], atol=5e-4)
    assert rep["boundary_loads"]["balance_correction"] < 1e-2
    c = rep["comparison"]
    print("DEM comparison:", c["sigma_l2_rel"], c["by_distance_from_boundary"])
    assert c["sigma_l2_rel"] < 0.15
    assert_three_baselines(c)
    assert rep["coulomb"]["mohr_coulomb"]["area_fraction"] == 0.0
    assert rep["network"]["euler_ok"]


def test_packing_loads_from_the_on_disk_stage_cache():
    """A case loaded by its packing's forces runs again from the on-disk stage cache (the
    boundary data then meets equal, not identical, domain pieces) with the same answer."""
    from workbench.services.cache import stage_cache

    case = _small_dense("discrete-uniaxial.toml", [16.0, 16.0], seed=4)
    case["fabric"]["M"] = 60.0
    first = run_case(load_case(case), write=False)
    assert first.ok, first.error
    stage_cache.clear(disk=False)           # what a new process sees: the disk only
    again = run_case(load_case(case), write=False)
    assert again.ok, again.error
    a, b = first.report()["comparison"], again.report()["comparison"]
    assert b["sigma_l2_rel"] == pytest.approx(a["sigma_l2_rel"], rel=1e-12)
