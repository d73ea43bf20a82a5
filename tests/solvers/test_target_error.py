"""[solver] target_error: the p/p+1 estimate is met, bounds the true error of the returned
solution, and is not wildly pessimistic (manufactured solutions with known exact stress)."""

import pytest

pytest.importorskip("mfem")

from stressgeo_plugins.backends import mfem_adaptive  # noqa: E402
from stressgeo_plugins.bench.problems import PROBLEMS  # noqa: E402

from workbench import load_case, run_case  # noqa: E402


@pytest.mark.parametrize("name, target", [("aniso-square", 1e-4), ("variable-disk", 1e-3)])
def test_target_error_is_met_and_honest(name, target):
    pr = PROBLEMS[name]
    case = pr.case("mfem", h=0.5 if pr.square else 1.0, order=3, structured=pr.square,
                   target_error=target)
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    info = res.solution.info
    true = res.errors["sigma_l2_rel"]
    assert info["error_estimate"] <= target
    assert true <= info["error_estimate"] <= 100 * true
    assert info["order"] == info["estimate_of_order"] + 1
    rep = res.report()
    assert rep["solver"]["error_estimate"] == info["error_estimate"]
    assert rep["errors"]["sigma_l2_rel"] == true


def test_unreachable_target_is_an_error(monkeypatch):
    monkeypatch.setattr(mfem_adaptive, "MAX_HALVINGS", 0)
    case = PROBLEMS["aniso-square"].case("mfem", h=0.5, order=6, structured=True,
                                         target_error=1e-12)
    res = run_case(load_case(case), write=False)
    assert not res.ok
    assert "target_error = 1e-12 not reached" in str(res.error)


def test_the_issue_problem_validates():
    """The derived right-hand side of the benchmark's ψ and F is long (over 400 syntax nodes)
    but derived, not typed: the input size limits must not refuse it."""
    res = run_case(load_case(PROBLEMS["aniso-square"].case("mfem", h=0.5, order=4,
                                                           structured=True)), write=False)
    assert res.ok, res.error
    assert res.errors["sigma_l2_rel"] < 1e-2
