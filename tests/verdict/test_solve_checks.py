"""The continuum behaviour tests as checks of the solve (docs/theory.md §6): a resolved solve
matches its exact reference, an under-resolved one is flagged with advice and gets no label,
the verdict never reads them, and unresolvable Saint-Venant inputs are refused."""

import copy

import pytest

from workbench import load_case, run_case
from workbench.errors import CaseError
from workbench.run.validate import validate_case

DEPTHS = [0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2]


def layer_case(Fxx, Fyy, h, tests=("point_load", "saint_venant")):
    verdict = {}
    if "point_load" in tests:
        verdict["point_load"] = {"width": 0.1, "depths": DEPTHS}
    if "saint_venant" in tests:
        verdict["saint_venant"] = {"periods": 8}
    return {"case": {"name": "checks"},
            "domain": {"shape": "rectangle", "bounds": [-4.0, -3.0, 4.0, 0.0]},
            "fabric": {"estimator": "expression", "Fxx": Fxx, "Fyy": Fyy},
            "solver": {"backend": "fd", "h": h}, "verdict": verdict}


def test_resolved_solve_matches_its_exact_reference():
    """Isotropic layer 8 × 3, fd h = 0.04: the point-load profiles within 1 % of the exact
    periodic layer over the middle half of the side, the periodic load's decay within 2 % of
    the exact layer free at its bottom (tolerance of the check: 5 %); labelled; the verdict
    is the one without the tests."""
    res = run_case(load_case(layer_case(0.5, 0.5, 0.04)), write=False)
    assert res.ok, res.error
    sc = res.classification.numbers["solve_checks"]
    pl, sv = sc["point_load"], sc["saint_venant"]
    print(pl["relative_difference"], sv["relative_difference"])
    assert pl["reference"].startswith("exact") and sv["reference"].startswith("exact")
    assert pl["relative_difference"] < 0.01 and sv["relative_difference"] < 0.02
    assert pl["tolerance"] == 0.05
    assert pl["resolved"] and sv["resolved"] and sc["resolved"]
    assert pl["indicates"] == "elliptic" and pl["label"].startswith("elastic-like")
    assert sv["measured"] == pytest.approx(sv["exact"], rel=0.02)
    plain = run_case(load_case({k: v for k, v in layer_case(0.5, 0.5, 0.04).items()
                                if k not in ("verdict", "solver")}), write=False)
    assert res.classification.verdict == plain.classification.verdict
    assert res.classification.numbers["basis"] == plain.classification.numbers["basis"]


def test_coarse_strongly_anisotropic_solve_is_flagged_unresolved():
    """λmax/λmin = 1e4 with the major axis across the layer (a beam as narrow as the patch,
    its edges sharp over 0.01 z): fd h = 0.04 is flagged unresolved by the a-priori bound
    and by its exact reference (off by > 10 %), with the h that would resolve it, and no
    behaviour label; its residual is at rounding all the same."""
    res = run_case(load_case(layer_case(1e-4, 1.0, 0.04, ("point_load",))), write=False)
    assert res.ok, res.error
    pl = res.classification.numbers["solve_checks"]["point_load"]
    print(pl["why"], pl["advice"])
    assert pl["unresolved"] and not pl["resolved"]
    assert pl["apriori"]["ok"] is False and pl["apriori"]["points_per_feature"] < 0.2
    assert pl["relative_difference"] > 0.1
    assert pl["advice"].startswith("h = ") and "now 0.04" in pl["advice"]
    assert pl["indicates"] is None and pl["label"].startswith("unresolved solve")
    assert pl["residual"] < 1e-8


def test_soft_along_the_side_is_checked_against_the_finite_layer():
    """diag(1e-8, 1), 8 periods on the 8 × 3 layer: the solve's decay length 2.459 λ is the
    finite layer's exact value (the half-plane's is 1716 λ)."""
    res = run_case(load_case(layer_case(1e-8, 1.0, 0.04, ("saint_venant",))), write=False)
    assert res.ok, res.error
    sv = res.classification.numbers["solve_checks"]["saint_venant"]
    assert sv["exact"] == pytest.approx(2.459, abs=1e-3)
    assert sv["measured"] == pytest.approx(sv["exact"], rel=0.01)
    assert sv["half_plane"] > 1000 and sv["resolved"]


@pytest.mark.parametrize("periods, fragment", [(1000, "below 4 mesh sizes"),
                                               (60, "below 4 mesh sizes")])
def test_unresolvable_saint_venant_wavelength_is_refused(periods, fragment):
    case = layer_case(0.5, 0.5, 0.04, ("saint_venant",))
    case["verdict"]["saint_venant"]["periods"] = periods
    with pytest.raises(CaseError) as info:
        validate_case(load_case(case), write=False)
    msg = str(info.value)
    assert "[verdict.saint_venant] periods" in msg or "verdict.saint_venant.periods" in msg
    assert fragment in msg


def test_behaviour_never_changes_the_verdict():
    """Whatever the behaviour tests say, the classification keeps its verdict and basis."""
    case = copy.deepcopy(layer_case(1e-4, 1.0, 0.04, ("point_load",)))
    res = run_case(load_case(case), write=False)
    assert res.classification.numbers["solve_checks"]["point_load"]["unresolved"]
    assert res.classification.verdict == "elliptic"
    assert res.classification.numbers["basis"] != "behaviour"


def _grain_test(name, transmission, numbers):
    return {"test": name, "medium": "grains", "transmission": transmission,
            "label": "x", "numbers": numbers}


def test_grains_answer_says_where_the_packing_departs_from_the_continuum():
    from workbench.continuum.behaviour import grain_answer

    sv = {"decay_length_over_wavelength": 1.5, "exact_decay_length_over_wavelength": 0.207,
          "ratio_to_exact": 7.22}
    pl = {"spread": {"rms": [1.0, 2.0], "rms_fit": None, "resolved_depths": 6},
          "pattern": "elastic-like: RMS spread ∝ z^0.92"}
    out = grain_answer([_grain_test("saint_venant", "no decay", sv),
                        _grain_test("point_load", "elastic-like", pl)], [])
    assert out["transmission"] == "no decay" and out["obeys_continuum"] is False
    assert "7.22× the continuum's exact 0.207" in out["statement"]
    assert out["saint_venant"]["ratio_to_continuum"] == 7.22
    both = grain_answer([_grain_test("saint_venant", "elastic-like", {**sv, "ratio_to_exact": 1.1}),
                         _grain_test("point_load", "elastic-like", pl)], [])
    assert both["transmission"] == "elastic-like" and both["obeys_continuum"] is True
    assert both["statement"] is None
    assert grain_answer([_grain_test("point_load", None, pl)], [])["transmission"] is None


def test_resolution_advice_and_finer_parameters():
    from types import SimpleNamespace

    from pydantic import BaseModel

    from workbench.continuum import resolution

    class FE(BaseModel):
        h: float
        order: int = 3
        refine: list = []
        refine_h: float | None = None
        refine_grade: float = 0.5

    fe = FE(h=0.5, order=4, refine=[[0.0, 0.0]], refine_h=0.03)
    assert resolution.local_size(fe, (0.0, -0.4)) == pytest.approx(0.23)
    assert resolution.local_size(fe, (3.0, 0.0)) == 0.5
    assert resolution.finer(fe).order == 5
    assert resolution.finer(FE(h=0.5, order=8)).h == 0.25
    b = resolution.apriori(0.01, [0.4], fe, [(0.0, -0.4)])   # feature 0.004 vs 0.23/4
    assert b["ok"] is False and b["points_per_feature"] == pytest.approx(0.004 / 0.0575)
    assert "refine_h = " in b["advice"] and "order = 4" in b["advice"]
    fd = SimpleNamespace(h=0.04)
    b = resolution.apriori(1.0, [0.4], fd, [(0.0, -0.4)])
    assert b["ok"] and b["points_per_feature"] == pytest.approx(10.0)
    assert resolution.apriori(1.0, [0.4], SimpleNamespace(), [(0, 0)])["ok"] is None
