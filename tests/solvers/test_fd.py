"""Finite-difference backend against exact solutions (docs/theory.md §4)."""

import copy

import numpy as np
import pytest

from tests.conftest import read_case
from workbench import load_case, run_case
from workbench.errors import SolverError


def orders(errors, hs):
    e, h = np.asarray(errors), np.asarray(hs)
    return np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])


HS = [0.1, 0.05, 0.025]


@pytest.fixture(scope="module")
def mms_runs():
    """The manufactured case solved at three grid spacings (shared by the tests below)."""
    runs = []
    for h in HS:
        case = copy.deepcopy(read_case("aniso-mms.toml"))
        case["solver"]["h"] = h
        res = run_case(load_case(case), write=False)
        assert res.ok, res.error
        runs.append(res)
    return runs


def test_manufactured_solution_converges_at_second_order(mms_runs):
    """Variable anisotropic fabric, non-polynomial ψ, 2×1 rectangle, three refinements."""
    psi_err, sig_err = [], []
    for res in mms_runs:
        assert res.solution.residual < 1e-10
        psi_err.append(res.errors["psi_l2_rel"])
        sig_err.append(res.errors["sigma_l2_rel"])
    print("fd MMS: h", HS, "psi", psi_err, "sigma", sig_err)
    assert np.all(orders(psi_err, HS) >= 1.8)
    assert np.all(orders(sig_err, HS) >= 1.8)
    assert sig_err[-1] < 1e-4


def test_fields_reproduce_the_nodal_values_to_rounding(mms_runs):
    """res.fields at the grid nodes gives back the solve's own nodal ψ and σ (an exact
    interpolating spline, not an iterative one)."""
    for res in mms_runs:
        q = res.solution.quadrature()
        got = res.fields(q.points)
        scale_psi, scale_sig = np.abs(q.psi).max(), np.abs(q.stress).max()
        assert np.abs(got["psi"] - q.psi).max() <= 1e-12 * scale_psi
        for c, name in enumerate(("sigma_xx", "sigma_yy", "sigma_xy")):
            assert np.abs(got[name] - q.stress[:, c]).max() <= 1e-12 * scale_sig


def test_fields_off_the_grid_converge_at_second_order(mms_runs):
    """ψ and σ from res.fields at random points (not nodes) against the exact solution: the
    error falls like h², the solve's own order (the interpolation adds only O(h⁴))."""
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = mms_runs[0].domain.params["bounds"]
    pts = np.column_stack([rng.uniform(x0, x1, 400), rng.uniform(y0, y1, 400)])
    exact = mms_runs[0].problem.exact
    psi_ex, sig_ex = exact.psi(pts[:, 0], pts[:, 1]), exact.stress(pts)
    e_psi, e_sig = [], []
    for res in mms_runs:
        f = res.fields(pts)
        e_psi.append(np.abs(f["psi"] - psi_ex).max() / np.abs(psi_ex).max())
        sig = np.column_stack([f["sigma_xx"], f["sigma_yy"], f["sigma_xy"]])
        e_sig.append(np.abs(sig - sig_ex).max() / np.abs(sig_ex).max())
    print("fd fields at random points: h", HS, "psi", e_psi, "sigma", e_sig)
    assert np.all(orders(e_psi, HS) >= 1.8) and e_psi[-1] < 1e-6
    assert np.all(orders(e_sig, HS) >= 1.7)


def test_fields_outside_the_grid_are_refused(mms_runs):
    with pytest.raises(ValueError, match="outside the grid"):
        mms_runs[0].solution.psi(np.array([[5.0, 0.5]]))


@pytest.mark.parametrize("name", ["uniform-compression.toml", "traction-uniform.toml"])
def test_uniform_load_gives_uniform_stress_to_round_off(name):
    res = run_case(load_case(read_case(name)), write=False)
    assert res.ok, res.error
    q = res.solution.quadrature()
    np.testing.assert_allclose(q.stress, np.tile([1.0, 2.0, 0.3], (len(q.stress), 1)),
                               atol=1e-10)


def test_stress_evaluable_anywhere(mms_case):
    res = run_case(load_case(mms_case), write=False)
    pts = np.array([[0.33, 0.41], [1.7, 0.9], [1.0, 0.5]])
    exact = res.problem.exact.stress(pts)
    got = res.solution.stress(pts)
    assert np.abs(got - exact).max() < 5e-3 * np.abs(exact).max()
    np.testing.assert_allclose(res.solution.psi(pts),
                               res.problem.exact.psi(pts[:, 0], pts[:, 1]), rtol=1e-4)


def test_unreachable_residual_is_a_solver_error(mms_case):
    mms_case["solver"]["residual_tol"] = 1e-30
    res = run_case(load_case(mms_case), write=False)
    assert isinstance(res.error, SolverError)
    assert "did not converge" in str(res.error) and "residual_tol" in str(res.error)
    assert res.classification.verdict == "elliptic"  # the verdict survives the failure


@pytest.mark.parametrize("scale", [1e-8, 1e8])
def test_fabric_magnitude_does_not_change_the_answer(mms_case, scale):
    """Δ(cF:∇∇ψ) = c f has the same ψ for every c > 0: a stability check of the row scaling."""
    mms_case["solver"]["h"] = 0.05
    ref = run_case(load_case(mms_case), write=False).errors
    mms_case["fabric"] = {"estimator": "expression", "Fxx": f"{scale}*(1 + 0.3*x)",
                          "Fxy": f"{scale}*0.1*sin(y)", "Fyy": f"{scale}*0.6"}
    res = run_case(load_case(mms_case), write=False)
    assert res.ok, res.error
    assert res.errors["sigma_l2_rel"] == pytest.approx(ref["sigma_l2_rel"], rel=1e-6)


@pytest.mark.parametrize("ratio", [1e-2, 1e-4, 1e-6])
def test_near_degenerate_anisotropy_stays_accurate(mms_case, ratio):
    """λmin/λmax down to 1e-6: the error stays at the isotropic level (no loss to round-off)."""
    mms_case["solver"]["h"] = 0.05
    mms_case["fabric"] = {"estimator": "expression", "Fxx": "1 + 0.3*x", "Fyy": f"{ratio}"}
    res = run_case(load_case(mms_case), write=False)
    assert res.ok and res.solution.residual < 1e-12
    assert res.errors["sigma_l2_rel"] < 2e-4
