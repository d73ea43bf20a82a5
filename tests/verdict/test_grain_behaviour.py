"""Behaviour on the grain network (docs/theory.md §6, §9): the isostatic synthetic packing's own
forces under a point load and a periodic boundary load, coarse-grained and read like the
continuum's."""

import copy

import numpy as np
import pytest

from tests.conftest import read_case
from workbench import load_case, run_case


def small_case():
    case = copy.deepcopy(read_case("grains-behaviour.toml"))
    case["packing"]["size"] = [60.0, 30.0]
    case["fabric"]["kernel_width"] = 3.5
    case["solver"]["h"] = 0.75
    case["verdict"]["point_load"] = {"width": 6.0, "force": 6.0,
                                     "depths": [4.0, 6.0, 8.0, 10.0, 12.0, 14.0]}
    case["verdict"]["saint_venant"] = {"periods": 3}
    return case


def test_behaviour_runs_on_both_media():
    res = run_case(load_case(small_case()), write=False)
    assert res.ok, res.error
    beh = res.classification.numbers["behaviour"]
    got = {(t["test"], t["medium"]) for t in beh["tests"]}
    assert got == {("point_load", "continuum"), ("point_load", "grains"),
                   ("saint_venant", "continuum"), ("saint_venant", "grains")}
    for t in beh["tests"]:
        if t["medium"] == "grains":
            fs = t["force_solve"]
            # the network's forces: Newton's laws to round-off on an isostatic count
            assert fs["isostatic"] and fs["residual"] < 1e-10
        assert t["indicates"] in ("elliptic", "hyperbolic") and t["label"]
    # the continuum with the packing's (nearly homogeneous) fabric decays as its mean does
    sv = next(t for t in beh["tests"] if t["test"] == "saint_venant"
              and t["medium"] == "continuum")
    assert sv["numbers"]["ratio_to_exact"] == pytest.approx(1.0, abs=0.15)
    # the grains' behaviour is the packing's answer, beside the type that is the verdict
    c = res.classification.numbers
    assert c["basis"] == "type"
    assert res.classification.verdict == c["type"] == "elliptic"
    grains = c["grains"]
    assert grains["transmission"] in ("elastic-like", "ray-like", "no decay")
    assert grains["equation_type"] == c["type"]
    assert set(grains) >= {"point_load", "saint_venant", "obeys_continuum", "statement"}
    if grains["transmission"] != "elastic-like":
        assert grains["obeys_continuum"] is False
        assert "does not obey the continuum theory" in grains["statement"]
    assert set(c["solve_checks"]) >= {"point_load", "saint_venant", "resolved"}


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 5])
def test_isostatic_network_decays_slower_than_its_continuum(seed):
    """The shipped grains-behaviour case over four packings: the network's periodic-load
    stress decays at least 2.5× slower than the homogeneous mean fabric's (the continuum with
    the same fabric within 15 % of it), reported as the packing's answer "no decay" beside an
    elliptic type, and its point-load peak widths do not grow like z."""
    case = copy.deepcopy(read_case("grains-behaviour.toml"))
    case["packing"]["seed"] = seed
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    tests = {(t["test"], t["medium"]): t for t in
             res.classification.numbers["behaviour"]["tests"]}
    grains = tests[("saint_venant", "grains")]["numbers"]
    cont = tests[("saint_venant", "continuum")]["numbers"]
    print(seed, grains["ratio_to_exact"], cont["ratio_to_exact"])
    assert grains["ratio_to_exact"] is None or grains["ratio_to_exact"] > 2.5
    assert cont["ratio_to_exact"] == pytest.approx(1.0, abs=0.15)
    answer = res.classification.numbers["grains"]
    assert answer["transmission"] == "no decay" and answer["obeys_continuum"] is False
    assert "does not obey the continuum theory" in answer["statement"]
    assert res.classification.numbers["solve_checks"]["resolved"]
    pl = tests[("point_load", "grains")]["numbers"]
    betas = [t["width_fit"]["beta"] for t in pl["tracks"]
             if t["kind"] != "short" and t["width_fit"] is not None]
    assert not all(abs(b - 1) <= 0.15 for b in betas) or not betas
    assert np.isfinite(pl["min_normal_stress_ratio"])
