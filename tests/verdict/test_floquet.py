"""Floquet–Bloch exponents of Δ(F:∇∇ψ) for x-periodic fabrics (docs/theory.md §6), checked
against closed forms: homogeneous F (the roots of |k|² k·F·k = 0), the factorisation
Δ ∘ L_F of the operator, stripes (a self-adjoint problem: real exponents), the WKB short-wave
limit, and indefinite controls (purely oscillatory exponents)."""

import copy

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from tests.conftest import read_case
from workbench import load_case, run_case
from workbench.continuum import floquet
from workbench.continuum.fabric import FabricField, FabricSample, symmetric
from workbench.errors import CaseError, FabricError


class Formula(FabricField):
    """F(x, y) from three numpy functions (only F is needed here)."""

    def __init__(self, fxx, fxy, fyy):
        self.f = (fxx, fxy, fyy)

    def evaluate(self, points):
        x, y = points[:, 0], points[:, 1]
        comps = [np.broadcast_to(np.asarray(f(x, y), float), x.shape) for f in self.f]
        n = len(points)
        return FabricSample(symmetric(*comps), np.zeros((n, 2)), np.zeros((n, 2, 2)))


def stripes(a, P, angle=0.0):
    """F = δ + a cos(2πx/P) e eᵀ with e at ``angle`` to x."""
    c, s = np.cos(angle), np.sin(angle)

    def wave(x):
        return a * np.cos(2 * np.pi * x / P)
    return Formula(lambda x, y: 1 + wave(x) * c * c, lambda x, y: wave(x) * c * s,
                   lambda x, y: 1 + wave(x) * s * s)


def rotating(r, P):
    """F = R(πx/P) diag(1, 1/r) R(πx/P)ᵀ: the axis turns by π (F repeats) over P."""
    b = 1.0 / r
    return Formula(lambda x, y: (1 + b) / 2 + (1 - b) / 2 * np.cos(2 * np.pi * x / P),
                   lambda x, y: (1 - b) / 2 * np.sin(2 * np.pi * x / P),
                   lambda x, y: (1 + b) / 2 - (1 - b) / 2 * np.cos(2 * np.pi * x / P))


def same_multiset(a, b, scale):
    """Largest distance between two sets of complex numbers paired optimally."""
    assert len(a) == len(b)
    cost = np.abs(a[:, None] - b[None, :])
    i, j = linear_sum_assignment(cost)
    return float(cost[i, j].max() / scale)


@pytest.mark.parametrize("F", [(1.0, 0.4, 0.5), (1.0, 0.0, -0.5), (2.0, -0.3, 0.7)])
def test_homogeneous_fabric_matches_the_closed_form(F):
    """Every exponent of the 4N pencil against λ = ±k_n (the Laplacian factor) and
    λ = k_n(−i Fxy ± √det F)/Fyy (k·F·k = 0 with k = (k_n, −iλ)), k_n = 2πn/P + θ."""
    fxx, fxy, fyy = F
    P, N, theta = 1.5, 24, 0.3
    prof = floquet.periodic_profile(Formula(*(lambda x, y, v=v: v for v in F)), P,
                                    samples=128)
    spec = floquet.spectrum(prof, N, theta)
    k = 2 * np.pi * np.arange(-(N // 2), N // 2 + 1) / P + theta
    root = np.sqrt(complex(fxx * fyy - fxy**2))
    exact = np.concatenate([k, -k, k * (-1j * fxy + root) / fyy, k * (-1j * fxy - root) / fyy])
    assert same_multiset(spec.exponents, exact, np.abs(k).max()) < 1e-10
    report = floquet.analyse(prof, N, (0.0,))
    if fxx * fyy - fxy**2 > 0:
        expected = np.sqrt((fxx * fyy - fxy**2) / (fxx * fyy))   # the complex pair's ratio
        assert report["min_decay_ratio"] == pytest.approx(expected, rel=1e-9)
        assert report["short_wave_ratio"] == pytest.approx(expected, rel=1e-12)
        assert report["oscillatory_modes"] == 0
    else:   # indefinite: λ = ±i k_n √(−det)/Fyy − ..., purely oscillatory when Fxy = 0
        assert report["min_decay_ratio"] < 1e-12
        assert report["oscillatory_modes"] >= 2 * (N // 2)
    assert report["bloch"][0]["zero_exponents"] == 4   # 1, y, y², y³ (k_0 = 0)


def test_the_quartic_pencil_factorises_as_laplacian_times_L_F():
    """Δ(F:∇∇ψ) = Δ ∘ L_F: on the Fourier basis (D² + λ²)(T_ss D² + 2λ T_st D + λ² T_tt), so
    the 4N exponents are exactly {±k_n} and the 2N of the quadratic pencil of L_F alone
    (solved here on its own), for a rotating fabric, resolved or not."""
    P, N, theta = 2.0, 20, 0.25 * np.pi
    prof = floquet.periodic_profile(rotating(10, P), P, samples=256)
    A, k, n = floquet.pencil(prof, N, theta)
    quartic = floquet.spectrum(prof, N, theta).exponents
    # L_F alone, from the profile's own Toeplitz matrices: T_ss D² + 2λ T_st D + λ² T_tt
    Tss = A[0] / ((1j * k) ** 2)[:, None] / ((1j * k) ** 2)[None, :]
    Tst, Ttt = A[3] / (2j * k)[None, :], A[4]
    m = len(k)
    C = np.block([[np.zeros((m, m)), np.eye(m)],
                  [-np.linalg.solve(Ttt, Tss * ((1j * k) ** 2)[None, :]),
                   -np.linalg.solve(Ttt, 2 * Tst * (1j * k)[None, :])]])
    union = np.concatenate([k, -k, np.linalg.eigvals(C)])
    # equal up to rounding; where a Laplacian exponent nearly coincides with one of L_F the
    # pair is ill-conditioned and moves by ~√ε of the scale (2e-8 here), hence 1e-6
    assert same_multiset(quartic, union, np.abs(k).max()) < 1e-6


def test_the_expanded_operator_is_the_composition():
    """Δ(F:∇∇ψ) = F:∇∇Δψ + 2 ∂_m F_ij ∂_m∂_i∂_j ψ + (ΔF):∇∇ψ (docs/theory.md §4), symbolically
    for a variable anisotropic F and a non-polynomial ψ."""
    import sympy as sp

    x, y = sp.symbols("x y")
    F = sp.Matrix([[1 + sp.sin(x) * y**2, sp.cos(x + 2 * y) / 3], [sp.cos(x + 2 * y) / 3,
                                                                   2 + sp.exp(x / 3)]])
    psi = sp.exp(x / 2) * sp.sin(y) + x**3 * y**2
    v = (x, y)

    def lap(f):
        return sp.diff(f, x, 2) + sp.diff(f, y, 2)

    def ddot(G, f):
        return sum(G[i, j] * sp.diff(f, v[i], v[j]) for i in range(2) for j in range(2))

    lhs = lap(ddot(F, psi))
    grad_term = 2 * sum(sp.diff(F[i, j], v[m]) * sp.diff(psi, v[m], v[i], v[j])
                        for m in range(2) for i in range(2) for j in range(2))
    rhs = ddot(F, lap(psi)) + grad_term + ddot(F.applyfunc(lap), psi)
    assert sp.simplify(sp.expand(lhs - rhs)) == 0


@pytest.mark.parametrize("a", [0.3, 0.6, 0.9])
def test_stripes_have_real_exponents_only(a):
    """Stripes along x (Fxy = 0, Fyy = 1): L_F's exponents solve −Fxx p'' = λ² p, self-adjoint
    and positive in the weight 1/Fxx, so λ² ≥ 0; the Laplacian's are ±k_n. All exponents are
    real: min |Re λ|/|λ| = 1 up to rounding (1 − ratio ~ (Im/Re)²/2 ≲ 1e-20, tolerance 1e-9)."""
    P = 4.0
    out = floquet.analyse_fabric(stripes(a, P), P, modes=48, across=(-3.0, 0.0))
    assert out["definite"] and out["oscillatory_modes"] == 0
    assert out["min_decay_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert out["bloch"][0]["resolved"] >= 8 and out["bloch"][0]["zero_exponents"] == 4


@pytest.mark.parametrize("angle", [0.6, np.pi / 4])
def test_tilted_stripes_approach_the_short_wave_limit(angle):
    """Stripes whose direction e is tilted (Fxy ≠ 0): the exponents are complex; the smallest
    ratio is the WKB limit B/√(A² + B²) for |λ| → ∞, computed from F alone in closed form
    (A = ∮ Fxy/Fxx, B = ∮ √det F/Fxx) — an independent number, below 1."""
    P = 4.0
    out = floquet.analyse_fabric(stripes(0.6, P, angle), P, modes=48, across=(-1.0, 0.0))
    assert out["oscillatory_modes"] == 0
    assert out["short_wave_ratio"] < 0.999
    assert out["min_decay_ratio"] == pytest.approx(out["short_wave_ratio"], abs=1e-6)


@pytest.mark.parametrize("r, modes", [(10, 32), (100, 96)])
def test_rotating_fabric_has_no_propagating_mode(r, modes):
    """F = R(πx/P) diag(1, 1/r) Rᵀ (the axis turns through π over the period P): every
    converged exponent is real (min ratio 1), as the WKB limit says (A = ∮ Fxy/Fxx = 0 by the
    symmetry x → −x); in particular none is purely oscillatory. Values near 0.9 appear only
    among exponents that do not converge from N to 2N (spectral pollution)."""
    P = 2.0
    out = floquet.analyse_fabric(rotating(r, P), P, modes=modes, bloch=(0.0, 0.5),
                                 across=(-3.0, 0.0))
    print(f"rotating {r}:1", {k: out[k] for k in ("min_decay_ratio", "oscillatory_modes")},
          [(e["resolved"], e["resolved_window"], e["min_decay_ratio_unresolved"])
           for e in out["bloch"]])
    assert out["definite"] and out["oscillatory_modes"] == 0
    assert out["short_wave_ratio"] == pytest.approx(1.0, abs=1e-12)
    assert all(e["resolved"] >= 10 for e in out["bloch"])
    assert out["min_decay_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert out["extremal"]["decay_ratio"] == out["min_decay_ratio"]


def test_indefinite_stripes_have_oscillatory_modes():
    """Control: F = δ + 1.5 cos(2πx/P) ŷŷᵀ is indefinite where Fyy < 0; −p'' = λ² Fyy p with an
    indefinite weight has λ² < 0, that is purely imaginary λ: propagating modes, resolved."""
    P = 4.0
    out = floquet.analyse_fabric(stripes(1.5, P, np.pi / 2), P, modes=32, across=(-1.0, 0.0))
    assert not out["definite"]
    assert out["oscillatory_modes"] >= 2
    assert out["min_decay_ratio"] < 1e-12
    assert out["short_wave_ratio"] is None


def test_the_spectrum_converges_in_N():
    """The exponents at N modes and 2N agree inside the resolved window, the window widens
    with N, and the smallest exponents are the same from N = 32 to N = 64."""
    P = 2.0
    prof = floquet.periodic_profile(rotating(10, P), P, samples=1024)
    a, b = floquet.analyse(prof, 32), floquet.analyse(prof, 64)
    assert b["bloch"][0]["resolved_window"] > a["bloch"][0]["resolved_window"] > 5
    la = np.array([complex(*e["exponent"]) for e in a["lowest"]])
    lb = np.array([complex(*e["exponent"]) for e in b["lowest"]])
    n = min(len(la), len(lb))
    assert n >= 8
    # as sets: exponents of equal modulus (±π, ±2π here) may come in either order
    nearest = np.abs(la[:n, None] - lb[None, :]).min(axis=1)
    assert nearest.max() <= 1e-5 * np.abs(lb[:n]).max()


def test_a_fabric_that_is_not_periodic_is_refused():
    with pytest.raises(FabricError, match="period 2"):
        floquet.periodic_profile(Formula(lambda x, y: 1 + 0.1 * x, lambda x, y: 0.0,
                                         lambda x, y: 1.0), 2.0)
    with pytest.raises(FabricError, match="across the periodic axis"):
        floquet.periodic_profile(Formula(lambda x, y: 1 + 0.1 * np.cos(np.pi * x) * y,
                                         lambda x, y: 0.0, lambda x, y: 1.0), 2.0)


def test_the_shipped_case_reports_the_spectrum():
    res = run_case(load_case(read_case("verdict-floquet-rotating.toml")), write=False)
    assert res.ok, res.error
    out = res.report()["floquet"]
    assert out["axis"] == "x" and out["period"] == 2.0 and out["modes"] == 65
    assert out["check_modes"] == 129 and out["oscillatory_modes"] == 0
    assert out["min_decay_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert len(out["extremal"]["re"]) == floquet.MODE_POINTS
    assert "solve" not in res.stages and "floquet" in res.stages


def test_case_errors_name_the_key(tmp_path):
    case = copy.deepcopy(read_case("verdict-floquet-rotating.toml"))
    case["verdict"]["floquet"]["period"] = -1.0
    with pytest.raises(CaseError, match=r"verdict\.floquet.*period"):
        load_case(case)
    case["verdict"]["floquet"]["period"] = 2.0
    case["verdict"]["floquet"]["wavelength"] = 2.0
    with pytest.raises(CaseError, match="wavelength"):
        load_case(case)
    del case["verdict"]["floquet"]["wavelength"]
    case["verdict"]["floquet"]["period"] = 3.0     # the fabric's period is 2: refused
    with pytest.raises(CaseError, match="not a function of x alone with period 3") as info:
        run_case(load_case(case), write=False)     # by validation, before the run
    assert info.value.key == "verdict.floquet"


def test_exponents_of_L_F_are_roots_of_the_monodromy():
    """Independent of the Fourier basis: an exponent λ of L_F (θ = 0) is one for which
    F_xx p'' + 2λ F_xy p' + λ² F_yy p = 0 has a P-periodic solution, i.e. det(M(λ) − I) = 0
    for the monodromy matrix M of the ODE over one period (integrated to 1e-12). At the lowest
    resolved exponents of a rotating fabric that are not Laplacian ones (±k_n), all real, the
    real determinant changes sign within 1e-7 (relative) of the Fourier value."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    P = 2.0
    fab = rotating(10, P)
    out = floquet.analyse(floquet.periodic_profile(fab, P, samples=1024), 32)

    def gap(lam: float) -> float:
        def rhs(x, u):
            F = fab.evaluate(np.array([[x, 0.0]])).F[0]
            return [u[1], -(2 * lam * F[0, 1] * u[1] + lam**2 * F[1, 1] * u[0]) / F[0, 0]]
        M = np.column_stack([solve_ivp(rhs, (0, P), np.array(u0, float), method="DOP853",
                                       rtol=1e-12, atol=1e-14).y[:, -1]
                             for u0 in ([1, 0], [0, 1])])
        return float(np.linalg.det(M - np.eye(2)))

    k = 2 * np.pi * np.arange(1, 40) / P
    lams = [complex(*e["exponent"]) for e in out["lowest"]]
    lams = [lam for lam in lams if np.abs(np.abs(lam) - k).min() > 1e-6][:4]
    assert len(lams) >= 3
    for lam in lams:
        assert abs(lam.imag) <= 1e-10 * abs(lam)
        a, b = sorted([lam.real * (1 - 1e-7), lam.real * (1 + 1e-7)])
        root = brentq(gap, a, b, xtol=1e-14)
        assert abs(root - lam.real) <= 1e-7 * abs(lam), (lam, root)


def test_a_fabric_periodic_in_y_is_the_transposed_problem():
    """axis = "y": F(y) is analysed in the frame (s, t) = (y, x); the spectrum of the fabric
    with x and y exchanged (F_xx ↔ F_yy) along x is the same."""
    P = 2.0
    fx = rotating(10, P)
    fy = Formula(lambda x, y: fx.f[2](y, x), lambda x, y: fx.f[1](y, x),
                 lambda x, y: fx.f[0](y, x))
    a = floquet.analyse_fabric(fx, P, modes=24, across=(-1.0, 0.0))
    b = floquet.analyse_fabric(fy, P, modes=24, axis="y", across=(-1.0, 0.0))
    assert b["axis"] == "y"
    np.testing.assert_allclose([e["exponent"] for e in a["lowest"]],
                               [e["exponent"] for e in b["lowest"]], atol=1e-12)
    with pytest.raises(FabricError, match="not a function of x alone"):
        floquet.analyse_fabric(fy, P, modes=24, axis="x")
