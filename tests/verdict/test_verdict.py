"""The verdict of docs/theory.md §6: type and prediction against closed forms; the verdict is
the type, whether or not the prediction fires or behaviour is measured."""

import copy

import numpy as np
import pytest

from tests.conftest import read_case
from workbench import load_case, run_case
from workbench.continuum.fabric import FabricSample
from workbench.continuum.prediction import largest_generalised_eigenvalue, wavenumbers


def verdict(name):
    res = run_case(load_case(read_case(name)), write=False)
    assert res.ok and res.solution is None and "solve" not in res.stages
    return res.classification


def square(F, bounds=(-2.0, -2.0, 2.0, 2.0)):
    return {"case": {"name": "t"}, "domain": {"shape": "rectangle", "bounds": list(bounds)},
            "fabric": {"estimator": "expression", **F}, "output": {"formats": ["json"]}}


def test_homogeneous_is_elliptic_by_type():
    c = verdict("verdict-homogeneous.toml")
    assert c.verdict == "elliptic" and c.numbers["type"] == "elliptic"
    assert c.numbers["basis"] == "type" and c.numbers["behaviour"] is None
    assert c.numbers["dispersion"]["k_star_max"] == 0.0
    # F = [[1, .3], [.3, .25]]: eigenvalue ratio in closed form
    lmin = 0.625 - np.hypot(0.375, 0.3)
    lmax = 0.625 + np.hypot(0.375, 0.3)
    assert c.numbers["principal_symbol"]["min_eigenvalue_ratio"] == pytest.approx(lmin / lmax)


def test_degenerate_fabric_is_not_elliptic_and_is_refused():
    c = verdict("verdict-degenerate.toml")
    assert c.numbers["type"] == "degenerate" and c.verdict == "degenerate"
    assert c.numbers["basis"] == "type" and c.numbers["verdict"] == "degenerate"
    assert c.numbers["principal_symbol"]["degenerate_area_fraction"] == 1.0
    assert c.numbers["principal_symbol"]["where"]["bbox"] == [0.0, 0.0, 2.0, 1.0]
    case = read_case("verdict-degenerate.toml")
    case["solver"] = {"backend": "fd", "h": 0.1}
    case["loading"] = {"kind": "uniform", "stress": {"xx": 1.0, "yy": 1.0, "xy": 0.0}}
    res = run_case(load_case(case), write=False)
    # refused for the verdict's own reason, word for word
    assert not res.ok and res.classification.verdict == "degenerate"
    assert c.numbers["reasons"][0].startswith("type degenerate")
    assert c.numbers["reasons"][0] in str(res.error)


def test_small_negative_region_is_mixed():
    """Fyy = x - 0.05 on [0, 2]: negative on 2.5 % (the strip x < 0.05), most negative at
    x = 0 where λmin/λmax = -0.05."""
    c = verdict("verdict-negative.toml")
    ps = c.numbers["principal_symbol"]
    assert c.numbers["type"] == "mixed" and c.verdict == "mixed"
    assert ps["negative_area_fraction"] == pytest.approx(0.025)
    assert ps["where"]["area"] == pytest.approx(0.05)
    x0, y0, x1, y1 = ps["where"]["bbox"]
    assert x0 == 0.0 and x1 == pytest.approx(0.05, abs=ps["where"]["area_resolution"] ** 0.5)
    assert (y0, y1) == (0.0, 1.0)
    assert ps["min_eigenvalue_ratio"] == pytest.approx(-0.05) and ps["min_point"][0] == 0.0


def test_tolerance_sets_degenerate():
    """λmin/λmax = 1e-7: elliptic at the default tolerance 1e-9, degenerate at 1e-6."""
    case = square({"Fxx": "1", "Fyy": "1e-7"})
    assert run_case(load_case(case), write=False).classification.numbers["type"] == "elliptic"
    case["verdict"] = {"definite_tolerance": 1e-6}
    assert run_case(load_case(case), write=False).classification.numbers["type"] == \
        "degenerate"


def test_graded_isotropic_prediction_in_closed_form():
    """F = c δ, c = 1 + 0.5 r²: the gradient term leaves the direction normal to ∇c, so
    k*² = Δc / c = 2 / c; oscillatory where 2π/k* ≤ L, i.e. r² ≤ 2 (2 (L/2π)² - 1)."""
    case = square({"Fxx": "1 + 0.5*(x**2 + y**2)", "Fyy": "1 + 0.5*(x**2 + y**2)"})
    c = run_case(load_case(case), write=False).classification
    d = c.numbers["dispersion"]
    r2_min = 2 * (0.5 * 4.0 / 80) ** 2     # the cell centre nearest the origin
    assert d["k_star_max"] == pytest.approx(np.sqrt(2 / (1 + 0.5 * r2_min)), rel=1e-6)
    L = c.numbers["domain_scale_L"]
    r2 = 2 * (2 * (L / (2 * np.pi)) ** 2 - 1)
    assert d["oscillatory_area_fraction"] == pytest.approx(np.pi * r2 / 16, abs=0.01)
    assert d["without_gradient"]["oscillatory_area_fraction"] == d["oscillatory_area_fraction"]
    assert d["frozen_justified_fraction"] == 0.0
    # the criterion fires, but F is definite: the verdict is the type, and the prediction is
    # reported as the paper's heuristic that does not decide
    assert d["fires"] and c.numbers["prediction"]["fires"]
    assert c.verdict == "elliptic" and c.numbers["basis"] == "type"
    assert c.numbers["prediction"]["decides"] is False
    assert any(r.startswith("the paper's prediction") for r in c.numbers["reasons"])


def test_stripes_without_and_with_the_gradient_term():
    """Fxx = 1 + 0.6 sin(3πx): without the gradient term k*² = 0.6 (3π)² |s| / (1 - 0.6|s|)
    at s = sin(3πx) < 0; with it, b = ∂x Fxx k̂x³ vanishes only along y where ΔF has no
    component, so there is no real wavenumber."""
    case = read_case("verdict-stripes.toml")
    case.pop("solver")
    case["verdict"] = {}                      # type and prediction only
    c = run_case(load_case(case), write=False).classification
    d = c.numbers["dispersion"]
    x = -2 + 0.05 * (np.arange(80) + 0.5)     # the sample columns
    s = np.minimum(np.sin(3 * np.pi * x), 0)
    kmax = np.sqrt(0.6 * (3 * np.pi) ** 2 * -s / (1 + 0.6 * s)).max()
    assert d["without_gradient"]["k_star_max"] == pytest.approx(kmax, rel=1e-9)
    assert d["without_gradient"]["oscillatory_area_fraction"] == pytest.approx(0.5, abs=0.02)
    assert d["k_star_max"] < 1e-6 and d["oscillatory_area_fraction"] == 0.0


def _random_fabric(seed: int, n: int):
    """F (definite), ΔF and ∇F (symmetric in the tensor indices) at n points."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, 2, 2))
    F = A @ A.transpose(0, 2, 1) + 0.5 * np.eye(2)
    B = rng.normal(size=(n, 2, 2))
    G = rng.normal(size=(n, 2, 2, 2))
    return F, B + B.transpose(0, 2, 1), G + G.transpose(0, 1, 3, 2)


def test_wavenumbers_match_a_brute_force_direction_scan():
    """k* with the gradient term: the largest c/a over the zeros of the cubic form b(θ),
    found here on a fine grid of directions."""
    n = 40
    F, D, G = _random_fabric(3, n)
    k = wavenumbers(FabricSample(F, np.zeros((n, 2)), D, G), G)["k"]
    t = np.linspace(0, np.pi, 200001)
    kh = np.stack([np.cos(t), np.sin(t)], 1)
    for p in range(n):
        b = np.einsum("tm,ti,tj,mij->t", kh, kh, kh, G[p])
        a = np.einsum("ti,ij,tj->t", kh, F[p], kh)
        c = np.einsum("ti,ij,tj->t", kh, D[p], kh)
        zero = np.nonzero(np.sign(b[:-1]) * np.sign(b[1:]) < 0)[0]
        ref = max([np.sqrt(c[i] / a[i]) for i in zero if c[i] > 0], default=0.0)
        assert k[p] == pytest.approx(ref, rel=1e-3, abs=1e-9)


def test_points_where_the_fabric_does_not_vary_skip_the_scan_with_the_same_numbers():
    """∇F = 0 and ΔF = 0 at half the points: the scan (wavenumbers) gives k* = 0 there,
    ℓ_F = ∞ and no gradient weight, and so does the shortcut."""
    n = 20
    F, D, G = _random_fabric(4, n)
    D[::2], G[::2] = 0.0, 0.0
    full = wavenumbers(FabricSample(F, np.zeros((n, 2)), D, G), G)
    assert np.all(full["k"][::2] == 0) and np.all(full["k_without_gradient"][::2] == 0)
    assert np.all(full["gradient_weight"][::2] == 0)
    assert np.all(np.isinf(full["variation_length"][::2]))

    class Frozen:
        def laplacian_noise(self, points):
            return 0.0

    from workbench.continuum.prediction import predict

    numbers, arrays = predict(Frozen(), FabricSample(F, np.zeros((n, 2)), D, G),
                              np.zeros((n, 2)), np.ones(n, bool), 10.0, 0.0, 0.05)
    assert np.array_equal(arrays["k_star"], full["k"])
    assert np.array_equal(arrays["k_star_without_gradient"], full["k_without_gradient"])


def test_generalised_eigenvalue_matches_scipy():
    from scipy.linalg import eigh

    rng = np.random.default_rng(1)
    A = rng.normal(size=(50, 2, 2))
    F = A @ A.transpose(0, 2, 1) + 0.1 * np.eye(2)
    B = rng.normal(size=(50, 2, 2))
    D = B + B.transpose(0, 2, 1)
    ours = largest_generalised_eigenvalue(D, F)
    ref = [eigh(d, f, eigvals_only=True).max() for d, f in zip(D, F, strict=True)]
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-12)


def test_sampling_noise_alone_does_not_fire():
    """A homogeneous synthetic packing coarse-grained over few grains (M = 10): its ΔF is
    noise, within 3 noise levels almost everywhere, so the prediction does not fire."""
    case = read_case("synthetic-isotropic.toml")
    case["fabric"]["M"] = 125.0
    c = run_case(load_case(case), write=False).classification
    d = c.numbers["dispersion"]
    assert c.verdict == "elliptic"
    assert d["laplacian_noise"] > 0 and d["noise_area_fraction"] > 0.3
    assert d["oscillatory_area_fraction"] < 0.05


def test_maps_are_on_the_sample_grid():
    c = verdict("verdict-negative.toml")
    m = c.numbers["maps"]
    nx, ny = m["shape"]
    assert len(m["x"]) == nx and len(m["inside"]) == nx * ny == len(m["type_code"])
    codes = np.array(m["type_code"], dtype=float)
    assert np.mean(codes == 2) == pytest.approx(0.025)   # the negative strip
    # columns x < 0.05 (the first two of 80) are the negative ones
    assert all(codes.reshape(nx, ny)[:2].ravel() == 2) and not np.any(
        codes.reshape(nx, ny)[2:] == 2)


def test_neither_prediction_nor_behaviour_sets_the_verdict():
    """The graded isotropic layer: the prediction fires, the point-load response is elastic
    and the periodic load decays like the homogeneous fabric's: elliptic by type, the
    behaviour reported as checks of the solve."""
    case = copy.deepcopy(read_case("verdict-graded-isotropic.toml"))
    case["solver"]["h"] = 0.05
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    c = res.classification
    assert c.numbers["prediction"]["fires"] and not c.numbers["prediction"]["decides"]
    assert c.verdict == "elliptic" and c.numbers["basis"] == "type"
    checks = c.numbers["solve_checks"]
    assert set(checks) >= {"point_load", "saint_venant", "resolved"}
    tests = {t["test"]: t for t in c.numbers["behaviour"]["tests"]}
    assert abs(tests["point_load"]["numbers"]["width_exponent"] - 1.0) < 0.15
    sv = tests["saint_venant"]["numbers"]
    assert sv["ratio_to_exact"] == pytest.approx(1.0, abs=0.05)
    assert c.numbers["solve_checks"]["saint_venant"]["reference"].startswith("finer solve")


@pytest.mark.parametrize("kind, fires, tests", [
    ("elliptic", False, []),
    ("elliptic", True, []),
    ("mixed", False, []),
    ("degenerate", True, []),
    ("elliptic", True, [("continuum", "elliptic")]),
    ("elliptic", False, [("continuum", "hyperbolic"), ("grains", "hyperbolic")]),
    ("mixed", True, [("continuum", "elliptic")]),
    ("elliptic", False, [("grains", None)]),
])
def test_the_verdict_is_the_type_whatever_prediction_and_behaviour_say(kind, fires, tests):
    from workbench.continuum.verdict import decide, with_behaviour

    ps = {"type": kind, "tolerance": 1e-9, "min_eigenvalue_ratio": 0.5,
          "min_point": [0.0, 0.0], "where": None,
          "negative_area_fraction": 0.1 if kind == "mixed" else 0.0,
          "degenerate_area_fraction": 0.1 if kind == "degenerate" else 0.0}
    w0 = {"oscillatory_area_fraction": 0.3 if fires else 0.0, "k_star_max": 1.0,
          "fires": fires}
    d = {"fires": fires, "oscillatory_area_fraction": 0.3 if fires else 0.0, "k_star_max": 1.0,
         "frozen_justified_fraction": 0.0, "without_gradient": w0}
    c = decide({"type": kind, "area_threshold": 0.05, "principal_symbol": ps, "dispersion": d,
                "behaviour": None})
    if tests:
        beh = {"tests": [{"test": "saint_venant", "medium": m, "indicates": i, "label": "x",
                          "numbers": {}} for m, i in tests]}
        c = with_behaviour(c, beh)
        media = {m for m, _ in tests}
        assert (c.numbers["solve_checks"] is not None) == ("continuum" in media)
        assert (c.numbers["grains"] is not None) == ("grains" in media)
    assert c.verdict == kind and c.numbers["verdict"] == kind and c.numbers["basis"] == "type"
    assert c.numbers["prediction"]["fires"] == fires
    assert c.numbers["prediction"]["decides"] is False
    assert c.numbers["reasons"][0].startswith(f"type {kind}")
