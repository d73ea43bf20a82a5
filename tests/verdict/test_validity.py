"""Validity ratios of docs/theory.md §7 and the Coulomb check of §8, against hand numbers."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.continuum.validity import EPS, coulomb_check, validity_ratios
from workbench.errors import FabricError


def test_validity_ratios_known_numbers():
    r = validity_ratios(M=64.0, L=100.0, xi_f=2.0)
    assert r["sqrtM_over_L"] == pytest.approx(0.08)
    # ξ_f / (M^{5/6} L^{-4/3}) = 2 / (32 / 100^{4/3})
    assert r["xi_f_over_bound"] == pytest.approx(2.0 * 100.0 ** (4 / 3) / 32.0)
    assert r["xi_f6_over_M"] == pytest.approx(1.0)
    assert not r["holds"] and r["worst"] == "xi_f_over_bound"
    ok = validity_ratios(M=1e6, L=2000.0, xi_f=0.5)
    assert ok["holds"] and ok["sqrtM_over_L"] == pytest.approx(0.5)


@pytest.mark.parametrize("M, L, xi", [(0.0, 10.0, 1.0), (10.0, -1.0, 1.0),
                                      (10.0, 10.0, float("nan"))])
def test_validity_ratios_reject_bad_scales(M, L, xi):
    with pytest.raises(FabricError):
        validity_ratios(M, L, xi)


def test_levi_civita_convention():
    a, b = np.array([1.0, 2.0]), np.array([3.0, 5.0])
    assert a @ EPS @ b == a[0] * b[1] - a[1] * b[0]


def test_coulomb_check_hand_computed():
    # G = diag(0.7, 0.3), σ = [[1, τ], [τ, 1]]: G:σ = 1, (G·ε):σ = 0.7τ - 0.3τ = 0.4τ, so
    # (G·M±):σ = 1 ± 0.4τ/μ. With μ = 0.5: τ = 0 fine, τ = 2 violates M- (1 - 1.6 < 0),
    # τ = -2 violates M+; a tensile state (σ = -δ) violates everything.
    n = 4
    pts = np.arange(2 * n, dtype=float).reshape(n, 2)
    G = np.tile(np.diag([0.7, 0.3]), (n, 1, 1))
    stress = np.array([[1, 1, 0.0], [1, 1, 2.0], [1, 1, -2.0], [-1, -1, 0.0]])
    w = np.array([1.0, 2.0, 3.0, 4.0])
    r = coulomb_check(pts, stress, G, mu=0.5, weights=w)
    np.testing.assert_allclose(r["values"]["summed"], [1, 1, 1, -1])
    np.testing.assert_allclose(r["values"]["plus"], [1, 2.6, -0.6, -1])
    np.testing.assert_allclose(r["values"]["minus"], [1, -0.6, 2.6, -1])
    assert r["area_fraction_plus"] == pytest.approx(0.7)
    assert r["area_fraction_minus"] == pytest.approx(0.6)
    assert r["area_fraction_either"] == pytest.approx(0.9)
    assert r["area_fraction_summed"] == pytest.approx(0.4)
    np.testing.assert_array_equal(r["violated_points"], pts[1:])
    np.testing.assert_array_equal(r["violated_summed_points"], pts[3:])


def test_coulomb_check_isotropic_fabric_and_pressure_never_fails():
    rng = np.random.default_rng(0)
    n = 50
    G = np.tile(0.5 * np.eye(2), (n, 1, 1))
    p = rng.random(n) + 0.1
    stress = np.stack([p, p, np.zeros(n)], 1)
    r = coulomb_check(rng.random((n, 2)), stress, G, mu=0.3)
    assert r["area_fraction_either"] == 0.0 and r["min_summed"] > 0


def test_coulomb_check_errors():
    G = np.tile(np.eye(2), (2, 1, 1))
    s = np.ones((2, 3))
    with pytest.raises(FabricError, match="μ > 0"):
        coulomb_check(np.zeros((2, 2)), s, G, mu=0.0)
    with pytest.raises(FabricError, match="need points"):
        coulomb_check(np.zeros((2, 2)), np.ones((2, 2)), G, mu=0.5)
    with pytest.raises(FabricError, match="weights"):
        coulomb_check(np.zeros((2, 2)), s, G, mu=0.5, weights=np.array([-1.0, 1.0]))


def test_coulomb_summary_is_json_ready():
    import json

    from workbench.continuum.validity import coulomb_summary

    n = 3
    pts = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]])
    G = np.tile(np.eye(2) / 2, (n, 1, 1))
    stress = np.array([[1.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [-2.0, -1.0, 0.0]])
    s = coulomb_summary(coulomb_check(pts, stress, G, mu=0.5))
    json.dumps(s)
    assert s["where"]["count"] == 2 and s["where"]["bbox"] == [1.0, 1.0, 3.0, 2.0]
    assert s["area_fraction_summed"] == pytest.approx(2 / 3)


def test_validity_from_fabric_converts_to_grain_diameters():
    from workbench.continuum.validity import validity_from_fabric

    r = validity_from_fabric({"M": 64.0, "xi_f": 4.0, "grain_diameter": 2.0}, L=200.0)
    ref = validity_ratios(64.0, 100.0, 2.0)
    assert r["xi_f6_over_M"] == pytest.approx(ref["xi_f6_over_M"])
    assert r["sqrtM_over_L"] == pytest.approx(0.08)
    with pytest.raises(FabricError, match="grain-scale"):
        validity_from_fabric({"mean": [1, 0, 1]}, L=10.0)
