"""The verdict of docs/theory.md §6: type and prediction against closed forms, and the verdict's
basis when behaviour is or is not measured."""

import copy

import numpy as np
import pytest

from workbench import load_case, run_case
from workbench.continuum.fabric import FabricSample
from workbench.continuum.prediction import largest_generalised_eigenvalue, wavenumbers

from .conftest import read_case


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
    assert c.numbers["type"] == "degenerate" and c.verdict == "hyperbolic"
    assert c.numbers["basis"] == "type"
    assert c.numbers["principal_symbol"]["degenerate_area_fraction"] == 1.0
    case = read_case("verdict-degenerate.toml")
    case["solver"] = {"backend": "fd", "h": 0.1}
    case["loading"] = {"kind": "uniform", "stress": {"xx": 1.0, "yy": 1.0, "xy": 0.0}}
    res = run_case(load_case(case), write=False)
    assert not res.ok and "type is degenerate" in str(res.error)


def test_small_negative_region_is_mixed():
    """Fyy = x - 0.05 on [0, 2]: negative on 2.5 % (2 of the 80 sample columns)."""
    c = verdict("verdict-negative.toml")
    assert c.numbers["type"] == "mixed" and c.verdict == "hyperbolic"
    assert c.numbers["principal_symbol"]["negative_area_fraction"] == pytest.approx(0.025)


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
    # predicted only, not measured: hyperbolic on the basis of the prediction, and says so
    assert c.verdict == "hyperbolic" and c.numbers["basis"] == "prediction"
    assert any("predicted only" in r for r in c.numbers["reasons"])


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


def test_behaviour_is_reported_beside_the_verdict():
    """The graded isotropic layer: the prediction fires; the point-load response spreads like
    z and the periodic load decays like a finer solve's. These check the solve
    (solve_checks) and never decide the verdict."""
    case = copy.deepcopy(read_case("verdict-graded-isotropic.toml"))
    case["solver"]["h"] = 0.05
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    c = res.classification
    assert c.numbers["prediction"]["fires"]
    assert c.numbers["basis"] != "behaviour"
    tests = {t["test"]: t for t in c.numbers["behaviour"]["tests"]}
    assert abs(tests["point_load"]["numbers"]["width_exponent"] - 1.0) < 0.15
    sv = tests["saint_venant"]["numbers"]
    assert sv["ratio_to_exact"] == pytest.approx(1.0, abs=0.05)
    assert c.numbers["solve_checks"]["saint_venant"]["reference"].startswith("finer solve")


@pytest.mark.parametrize("kind, fires, tests, verdict, basis, says", [
    ("elliptic", False, [], "elliptic", "type", None),
    ("elliptic", True, [], "hyperbolic", "prediction", None),
    ("mixed", False, [], "hyperbolic", "type", None),
    ("elliptic", True, [("continuum", "elliptic")], "elliptic", "behaviour", "not borne out"),
    ("elliptic", False, [("continuum", "elliptic"), ("grains", "hyperbolic")], "hyperbolic",
     "behaviour", "continuum and grain network disagree"),
    ("elliptic", False, [("grains", None)], "elliptic", "type", None),
])
def test_decide_combines_type_prediction_behaviour(kind, fires, tests, verdict, basis, says):
    from workbench.continuum.verdict import decide

    ps = {"type": kind, "tolerance": 1e-9, "min_eigenvalue_ratio": 0.5,
          "negative_area_fraction": 0.1 if kind == "mixed" else 0.0,
          "degenerate_area_fraction": 0.0}
    d = {"fires": fires, "oscillatory_area_fraction": 0.3 if fires else 0.0, "k_star_max": 1.0,
         "frozen_justified_fraction": 0.0,
         "without_gradient": {"oscillatory_area_fraction": 0.0}}
    beh = {"tests": [{"test": "saint_venant", "medium": m, "indicates": i, "label": "x"}
                     for m, i in tests]} if tests else None
    c = decide({"type": kind, "area_threshold": 0.05, "principal_symbol": ps, "dispersion": d,
                "behaviour": beh})
    assert c.verdict == verdict and c.numbers["basis"] == basis
    assert (c.numbers["disagreement"] is None) == (says is None)
    if says:
        assert says in c.numbers["disagreement"]
