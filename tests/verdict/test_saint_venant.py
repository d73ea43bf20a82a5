"""The Saint-Venant decay test (docs/theory.md §6, behaviour): the exact homogeneous half-plane
against the classical isotropic solution, and measured decay lengths of homogeneous
anisotropic layers against their exact values (the layer of the same thickness)."""

import numpy as np
import pytest

from tests.conftest import CASES
from workbench import load_case, run_case
from workbench.continuum import saint_venant as sv


def test_isotropic_half_plane_is_the_classical_solution():
    """σ_zz = P cos(qa) on the surface of an isotropic half-plane: σ_zz = P(1 + qz)e^{-qz},
    σ_aa = P(1 - qz)e^{-qz} (both ∝ cos), σ_az = P qz e^{-qz} (∝ sin) — the double root."""
    lam = 0.7
    q = 2 * np.pi / lam
    z = np.linspace(0, 2, 21)
    s_aa, s_zz, s_az = sv.exact_stress((2.0, 0.0, 2.0), lam, z)
    e = np.exp(-q * z)
    np.testing.assert_allclose(s_zz, (1 + q * z) * e, atol=1e-12)
    np.testing.assert_allclose(s_aa, (1 - q * z) * e, atol=1e-12)
    np.testing.assert_allclose(np.abs(s_az), q * z * e, atol=1e-12)


def test_exact_modes_solve_the_equation():
    """The fabric root μ_F annuls k·F·k, and Φ meets the traction conditions."""
    F = (0.7525, -0.4286826, 0.2575)
    q = 2 * np.pi
    muL, muF = sv.roots(F, q)
    assert abs(F[0] * q**2 + 2 * F[1] * q * muF + F[2] * muF**2) < 1e-12 * q**2
    assert muL.imag > 0 and muF.imag > 0
    s_aa, s_zz, s_az = sv.exact_stress(F, 1.0, np.array([0.0]))
    assert s_zz[0] == pytest.approx(1.0) and abs(s_az[0]) < 1e-12


@pytest.mark.parametrize("F, h, tol", [((1.0, 0.0, 1.0), 0.04, 0.01),
                                       ((0.1, 0.0, 1.0), 0.04, 0.01),
                                       ((1.0, 0.3, 0.25), 0.03, 0.03)])
def test_homogeneous_layer_decays_as_the_exact_half_plane(F, h, tol):
    """A layer 8 × 3 with 8 periods (λ = 1) on top: the decay length of the solved stress is
    the exact homogeneous value within tol; the asymptotic value λ/(2π min(1, √det/F_zz))."""
    case = {"case": {"name": "sv"}, "domain": {"shape": "rectangle",
                                              "bounds": [-4.0, -3.0, 4.0, 0.0]},
            "fabric": {"estimator": "expression", "Fxx": F[0], "Fxy": F[1], "Fyy": F[2]},
            "solver": {"backend": "fd", "h": h},
            "verdict": {"saint_venant": {"periods": 8}}}
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
    (t,) = res.classification.numbers["behaviour"]["tests"]
    n = t["numbers"]
    print(F, n["decay_length_over_wavelength"], n["exact_decay_length_over_wavelength"])
    assert n["decay_length_over_wavelength"] == pytest.approx(
        n["exact_decay_length_over_wavelength"], rel=tol)
    det = F[0] * F[2] - F[1] ** 2
    assert n["asymptotic_decay_length_over_wavelength"] == pytest.approx(
        1 / (2 * np.pi * min(1.0, np.sqrt(det) / F[2])))
    assert t["indicates"] == "elliptic" and res.classification.verdict == "elliptic"


@pytest.mark.requires("mfem", "gmsh")
def test_strong_anisotropy_is_checked_against_a_finer_solve():
    """λmax/λmin = 100 tilted 30° (the shipped case, mfem p = 5 refined along the beam):
    both checks resolved against p = 6 (point-load profiles within 2 %, decay within 0.1 %);
    the point load gives one skewed peak drifting with depth, w ∝ z, labelled elastic-like."""
    res = run_case(CASES / "verdict-anisotropic-100.toml", write=False)
    assert res.ok, res.error
    sc = res.classification.numbers["solve_checks"]
    assert sc["resolved"]
    assert sc["point_load"]["relative_difference"] < 0.02
    assert sc["saint_venant"]["relative_difference"] < 1e-3
    assert sc["saint_venant"]["reference"].startswith("finer solve")
    tests = {t["test"]: t for t in res.classification.numbers["behaviour"]["tests"]}
    r = tests["point_load"]["numbers"]
    main = max((t for t in r["tracks"] if t["kind"] != "short"),
               key=lambda t: np.mean(t["heights"]))
    assert main["kind"] == "ray" and abs(main["slope"]) > 1.0
    assert main["width_fit"]["beta"] == pytest.approx(1.0, abs=0.1)
    assert r["indicates"] == "elliptic" and r["pattern"].startswith("elastic-like")
    assert res.classification.verdict == "elliptic"
