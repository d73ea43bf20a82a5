"""Cheap rows of the stability benchmark: strong anisotropy and nearly degenerate fabrics solve
to the isotropic accuracy, a degenerate one is refused, loads scale exactly, σ rotates with
the problem, and a failed condition check is an error unless the case allows it."""

import numpy as np
import pytest

pytest.importorskip("mfem")

from stressgeo_plugins.bench import stability as st  # noqa: E402

from workbench import load_case, run_case  # noqa: E402

SQUARE = st.SQUARE


def _solve(kappa, **solver):
    return run_case(load_case(st._case(SQUARE, st.fabric(kappa), h=0.5, order=6,
                                       structured=True, **solver)), write=False)


def test_anisotropy_up_to_1e6_keeps_the_accuracy():
    iso = _solve(1.0)
    for kappa in (1e4, 1e6):
        res = _solve(kappa)
        assert res.ok, res.error
        assert res.solution.residual < 1e-12
        # the manufactured ψ is smooth: anisotropy must not cost accuracy (factor 3)
        assert res.errors["sigma_l2_rel"] < 3 * iso.errors["sigma_l2_rel"]
        assert res.solution.info["condition_estimate"] < 1e8


def test_degenerate_fabric_is_refused():
    for kappa in (1e10, 1e17):  # the verdict's tolerance calls λmin = 1e-10 degenerate
        res = _solve(kappa)
        assert not res.ok
        assert res.classification.verdict == "degenerate"
        assert "refused: type degenerate" in str(res.error)


def test_loads_scale_exactly():
    rows = st.load_scaling(scales=(1.0, 1e-12, 1e12))
    for r in rows:
        assert r["ok"] and r["scale_deviation"] < 1e-13
        assert r["sigma_error"] == pytest.approx(rows[0]["sigma_error"], rel=1e-9)


def test_stress_rotates_with_the_problem():
    row = st.rotation(angle=40.0, order=4)
    assert row["ok"]
    # same mesh, rotated data: the rotated σ differs by discretisation error only
    assert row["rotation_deviation"] < 5 * max(row["sigma_error"], row["sigma_error_unrotated"])
    assert row["rotation_deviation"] < 1e-3


def test_condition_check_is_an_error_unless_allowed():
    res = _solve(4.0, condition_limit=10.0)
    assert not res.ok
    assert "condition estimate" in str(res.error) and "allow_ill_conditioned" in str(res.error)
    ok = _solve(4.0, condition_limit=10.0, allow_ill_conditioned=True)
    assert ok.ok
    assert any("condition estimate" in w for w in ok.solution.info["warnings"])
    assert ok.solution.info["condition_estimate"] > 10.0


@pytest.mark.parametrize("kind", ["dense", "superlu"])
def test_condition_estimate_against_the_dense_condition_number(kind):
    import scipy.sparse as sps
    from stressgeo_plugins.backends.mfem_linalg import DenseFactor, SparseFactor

    rng = np.random.default_rng(0)
    n = 300
    K = (sps.random(n, n, density=0.02, random_state=rng)
         + sps.diags(np.logspace(0, 6, n))).tocsc()
    lu = DenseFactor(K) if kind == "dense" else SparseFactor(K)
    b = rng.standard_normal(n)
    assert np.linalg.norm(K @ lu.solve(b) - b) <= 1e-12 * np.linalg.norm(b)
    est = lu.condition()
    exact = np.linalg.cond(K.toarray(), 1)
    assert exact / 3 <= est <= exact * (1 + 1e-12)  # Hager–Higham: a lower bound, usually tight
