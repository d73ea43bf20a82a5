"""The equation's type, certified, is the verdict (docs/theory.md §6): small degenerate and
indefinite sets are found, definite fabrics are elliptic whatever the paper's criterion says,
and the verdict and the solvers give the same answer for the same reason."""

import numpy as np
import pytest

from tests.conftest import read_case
from workbench import load_case, run_case
from workbench.continuum.equation_type import point_ratio

#: the negative disk of the issue: Fyy = 1 - 1.05 exp(-r²/w²), negative for r < w √ln 1.05
CENTRE, W = (0.3137, -1.3709), 0.045
DISK = f"1 - 1.05*exp(-((x - {CENTRE[0]})**2 + (y + {-CENTRE[1]})**2)/{W}**2)"
LAYER = (-4.0, -3.0, 4.0, 0.0)
R0 = W * np.sqrt(np.log(1.05))
#: F = R(πx/2) diag(1, 0.1) Rᵀ
ROTATING = {"Fxx": "cos(pi*x/2)**2 + 0.1*sin(pi*x/2)**2",
            "Fxy": "0.9*sin(pi*x/2)*cos(pi*x/2)",
            "Fyy": "sin(pi*x/2)**2 + 0.1*cos(pi*x/2)**2"}
#: δ + 1e-3 short-wave noise (wavelengths 0.04-0.1, far below the domain)
NOISE = {"Fxx": "1 + 1e-3*sin(157*x + 3*y)*cos(101*y)",
         "Fxy": "1e-3*sin(83*x - 129*y + 1)",
         "Fyy": "1 + 1e-3*cos(171*y - 2*x)*sin(67*x + 0.4)"}


def case(F, bounds=(0.0, 0.0, 1.0, 1.0), **more):
    c = {"case": {"name": "t"}, "domain": {"shape": "rectangle", "bounds": list(bounds)},
         "fabric": {"estimator": "expression", **F}, "output": {"formats": ["json"]}}
    c.update(more)
    return c


def run(c):
    return run_case(load_case(c), write=False)


def grid_min_ratio(F_of, n=80, bounds=(0.0, 0.0, 1.0, 1.0)):
    """λmin/λmax at the cell centres of an n × n grid (what sampling alone sees)."""
    x0, y0, x1, y1 = bounds
    xs = x0 + (np.arange(n) + 0.5) * (x1 - x0) / n
    ys = y0 + (np.arange(n) + 0.5) * (y1 - y0) / n
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return point_ratio(F_of(X.ravel(), Y.ravel()), 0.0)[0].min()


def test_a_zero_on_a_line_the_grid_misses_is_degenerate():
    """Fyy = (x - 1/√2)²: zero on x = 1/√2, between the grid's columns (grid minimum 6.7e-7,
    above the tolerance 1e-9); the search lands on the line."""
    def F_of(x, y):
        return np.stack([np.stack([np.ones_like(x), 0 * x], -1),
                         np.stack([0 * x, (x - 2 ** -0.5) ** 2], -1)], -2)

    assert grid_min_ratio(F_of) > 1e-7
    c = run(read_case("verdict-line.toml")).classification
    ps = c.numbers["principal_symbol"]
    assert ps["type"] == "degenerate" and c.verdict == "degenerate"
    assert abs(ps["min_eigenvalue_ratio"]) <= 1e-9
    assert ps["min_point"][0] == pytest.approx(2 ** -0.5, abs=1e-4)
    where = ps["where"]
    assert all(abs(p[0] - 2 ** -0.5) < 1e-4 for p in where["points"])
    assert where["bbox"][3] - where["bbox"][1] > 0.5      # spread along the line


def test_a_negative_disk_between_the_samples_is_mixed_with_its_area():
    """Negative on a disk of radius 0.0099 (1.3e-5 of the layer) that no cell centre of the
    grid (spacing 0.1) reaches; found, located and measured on refined sub-cells."""
    shipped = read_case("verdict-disk.toml")
    assert shipped["fabric"]["Fyy"].replace(" ", "") == DISK.replace(" ", "")
    assert shipped["domain"]["bounds"] == list(LAYER)
    res = run(shipped)
    ps = res.classification.numbers["principal_symbol"]
    assert 2 not in res.classification.numbers["maps"]["type_code"]   # the grid sees none
    assert ps["type"] == "mixed" and res.classification.verdict == "mixed"
    assert ps["min_eigenvalue_ratio"] == pytest.approx(-0.05, rel=1e-6)
    assert ps["min_point"] == pytest.approx(CENTRE, abs=1e-5)
    assert ps["where"]["area"] == pytest.approx(np.pi * R0 ** 2, rel=0.01)
    assert ps["negative_area_fraction"] == pytest.approx(np.pi * R0 ** 2 / 24, rel=0.01)
    x0, y0, x1, y1 = ps["where"]["bbox"]
    assert x0 == pytest.approx(CENTRE[0] - R0, abs=2e-3) and x1 == pytest.approx(
        CENTRE[0] + R0, abs=2e-3)
    assert y0 == pytest.approx(CENTRE[1] - R0, abs=2e-3)


def test_the_negative_disk_is_refused_by_verdict_and_solvers_for_one_reason():
    """The run refuses the solve with the verdict's own reason; a backend called through the
    API (no verdict stage) refuses with the same sentence: no contradiction."""
    c = case({"Fxx": "1", "Fyy": DISK}, bounds=LAYER, solver={"backend": "fd", "h": 0.1},
             loading={"kind": "uniform", "stress": {"xx": 1.0, "yy": 1.0, "xy": 0.0}})
    res = run(c)
    reason = res.classification.numbers["reasons"][0]
    assert not res.ok and res.classification.verdict == "mixed"
    assert reason.startswith("type mixed") and reason in str(res.error)
    assert res.solution is None

    from workbench.continuum.equation_type import require_elliptic
    from workbench.errors import FabricError

    fabric, domain = res.fabric, res.domain
    with pytest.raises(FabricError) as err:
        require_elliptic(fabric, domain, "fd")
    assert reason in str(err.value)


def test_a_negative_sliver_at_a_curved_boundary_is_found_along_it():
    """A disk domain; the negative disk's centre 0.009 outside the boundary, so only a sliver
    0.0009 deep lies inside: the search along the arc finds it."""
    R, cx = 1.0, 1.009
    F = {"Fxx": "1", "Fyy": f"1 - 1.05*exp(-((x - {cx})**2 + y**2)/{W}**2)"}
    c = {"case": {"name": "t"}, "domain": {"shape": "disk", "center": [0.0, 0.0], "radius": R},
         "fabric": {"estimator": "expression", **F}, "output": {"formats": ["json"]}}
    ps = run(c).classification.numbers["principal_symbol"]
    assert ps["type"] == "mixed"
    assert np.hypot(*ps["min_point"]) == pytest.approx(R, abs=1e-6)
    assert ps["min_point"][1] == pytest.approx(0.0, abs=1e-4)


def test_rotating_definite_fabric_is_elliptic_though_the_criterion_fires():
    """F = R(πx/2) diag(1, 0.1) Rᵀ on [-4, 4] × [-3, 0]: λmin/λmax = 0.1 everywhere; the
    paper's criterion finds real wavenumbers on most of the layer, and does not decide."""
    shipped = read_case("verdict-rotating.toml")
    assert shipped["fabric"] == {"estimator": "expression", **ROTATING}
    c = run(shipped).classification
    n = c.numbers
    assert c.verdict == "elliptic" and n["type"] == "elliptic" and n["basis"] == "type"
    assert n["verdict"] == "elliptic"
    assert n["principal_symbol"]["min_eigenvalue_ratio"] == pytest.approx(0.1, rel=1e-9)
    p = n["prediction"]
    assert p["decides"] is False and "Δ ∘ L_F" in p["why"] and "Liouville" in p["why"]
    # the criterion fires on the whole layer, with and without the gradient term, and the
    # coefficients it freezes vary faster than its waves everywhere
    assert p["fires"] and p["oscillatory_area_fraction"] > 0.95
    assert p["without_gradient"]["oscillatory_area_fraction"] > 0.95
    assert p["frozen_justified_fraction"] == 0.0
    assert any(r.startswith("the paper's prediction") for r in n["reasons"])


def test_definite_fabric_with_short_wave_noise_is_elliptic():
    """F = δ + 1e-3 short-wave noise: ΔF ~ 30 |F| (k* up to ~6), definite everywhere."""
    c = run(case(NOISE, bounds=(-4.0, -3.0, 4.0, 0.0))).classification
    assert c.verdict == "elliptic" and c.numbers["basis"] == "type"
    assert c.numbers["principal_symbol"]["min_eigenvalue_ratio"] > 0.99
    # the paper's criterion fires on the noise (on most of the layer without the gradient
    # term), and does not decide
    p = c.numbers["prediction"]
    assert p["fires"] and p["without_gradient"]["oscillatory_area_fraction"] > 0.5
    assert p["decides"] is False


def test_nearly_degenerate_definite_fabric_is_elliptic_with_a_warning():
    c = run(case({"Fxx": "1 + 0.1*x", "Fyy": "1e-5"})).classification
    ps = c.numbers["principal_symbol"]
    assert c.verdict == "elliptic"
    assert ps["min_eigenvalue_ratio"] == pytest.approx(1e-5 / 1.1, rel=1e-6)
    assert "λmin/λmax" in ps["warning"] and f"{1e-5 / 1.1:.3g}" in ps["warning"]
    assert ps["warning"] in c.numbers["reasons"]


def test_a_constant_fabric_needs_no_search():
    c = run(case({"Fxx": "1", "Fxy": "0.2", "Fyy": "0.5"})).classification
    assert c.numbers["principal_symbol"]["search"]["local_minimisation"].startswith("none")


def test_the_grain_kernel_field_is_certified_too():
    """A coarse-grained synthetic packing: the search runs on the kernel field and finds a
    ratio no larger than the grid's."""
    res = run(read_case("synthetic-isotropic.toml"))
    ps = res.classification.numbers["principal_symbol"]
    assert ps["type"] == "elliptic" and ps["search"]["starts"] > 0
    grid = np.array(res.classification.numbers["maps"]["min_eigenvalue_ratio"], dtype=float)
    assert ps["min_eigenvalue_ratio"] <= np.nanmin(grid)


# -- the factorisation Δ(F:∇∇ψ) = Δ(L_F ψ) and its expansion (docs/theory.md §6) -----------

def _random_smooth(seed):
    import sympy as sp

    x, y = sp.symbols("x y")
    rng = np.random.default_rng(seed)

    def trig():
        a = rng.normal(size=4)
        k = rng.integers(1, 4, size=4)
        return (a[0] * sp.sin(k[0] * x + k[1] * y) + a[1] * sp.cos(k[2] * x - k[3] * y)
                + a[2] * x * y + a[3])

    F = sp.Matrix([[2 + trig(), trig()], [0, 2 + trig()]])
    F[1, 0] = F[0, 1]
    return x, y, F, trig() * sp.exp(0.3 * x)


def test_factorisation_identity_symbolically():
    """Δ(F:∇∇ψ) = F:∇∇Δψ + 2 ∂_m F_ij ∂_m∂_i∂_j ψ + (ΔF):∇∇ψ for random smooth F and ψ,
    at random points (the expansion the paper linearises, equal to the composition)."""
    import sympy as sp

    x, y, F, psi = _random_smooth(7)
    X = (x, y)
    lap = lambda f: sp.diff(f, x, 2) + sp.diff(f, y, 2)          # noqa: E731
    LF = lambda f: sum(F[i, j] * sp.diff(f, X[i], X[j]) for i in range(2)  # noqa: E731
                       for j in range(2))
    composed = lap(LF(psi))
    expanded = (LF(lap(psi))
                + 2 * sum(sp.diff(F[i, j], X[m]) * sp.diff(psi, X[m], X[i], X[j])
                          for m in range(2) for i in range(2) for j in range(2))
                + sum(lap(F[i, j]) * sp.diff(psi, X[i], X[j]) for i in range(2)
                      for j in range(2)))
    f = sp.lambdify((x, y), [composed, expanded], "numpy", cse=True)
    pts = np.random.default_rng(1).uniform(-2, 2, size=(50, 2))
    a, b = f(pts[:, 0], pts[:, 1])
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()


def test_factorisation_identity_by_finite_differences():
    """The discrete Laplacian of the discrete L_F ψ converges to the expanded operator at
    second order (error ratio ≈ 4 per halving of h)."""
    import sympy as sp

    x, y, F, psi = _random_smooth(11)
    X = (x, y)
    exact = sp.lambdify((x, y), (
        sum(F[i, j] * sp.diff(sp.diff(psi, x, 2) + sp.diff(psi, y, 2), X[i], X[j])
            for i in range(2) for j in range(2))
        + 2 * sum(sp.diff(F[i, j], X[m]) * sp.diff(psi, X[m], X[i], X[j])
                  for m in range(2) for i in range(2) for j in range(2))
        + sum((sp.diff(F[i, j], x, 2) + sp.diff(F[i, j], y, 2)) * sp.diff(psi, X[i], X[j])
              for i in range(2) for j in range(2))), "numpy", cse=True)
    Ff = [[sp.lambdify((x, y), F[i, j], "numpy") for j in range(2)] for i in range(2)]
    pf = sp.lambdify((x, y), psi, "numpy")
    errors = []
    for h in (0.04, 0.02, 0.01):
        n = int(round(1.0 / h))
        s = np.arange(-n - 2, n + 3) * h
        Xg, Yg = np.meshgrid(s, s, indexing="ij")
        P = pf(Xg, Yg)

        def d2(A, axis, h=h):
            return (np.roll(A, -1, axis) - 2 * A + np.roll(A, 1, axis)) / h ** 2

        Pxy = (np.roll(np.roll(P, -1, 0), -1, 1) - np.roll(np.roll(P, -1, 0), 1, 1)
               - np.roll(np.roll(P, 1, 0), -1, 1) + np.roll(np.roll(P, 1, 0), 1, 1)) / (4 * h * h)
        w = (Ff[0][0](Xg, Yg) * d2(P, 0) + 2 * Ff[0][1](Xg, Yg) * Pxy
             + Ff[1][1](Xg, Yg) * d2(P, 1))
        lw = d2(w, 0) + d2(w, 1)
        core = (slice(2, -2), slice(2, -2))
        errors.append(np.abs(lw[core] - exact(Xg, Yg)[core]).max())
    assert errors[0] / errors[1] == pytest.approx(4, rel=0.15)
    assert errors[1] / errors[2] == pytest.approx(4, rel=0.1)


def test_the_prediction_is_the_frozen_symbol_of_the_expansion():
    """With frozen coefficients and ψ = exp(i s k̂·r), the expansion gives
    s² (a s² - 2i b s - c) ψ with a, b, c the prediction's forms (prediction.py)."""
    import sympy as sp

    from workbench.continuum.prediction import _forms

    x, y, F, _ = _random_smooth(5)
    X = (x, y)
    p0 = {x: 0.3, y: -0.7}
    s, th = 1.7, 0.6
    k = (np.cos(th), np.sin(th))
    psi = sp.exp(sp.I * s * (k[0] * x + k[1] * y))
    F0 = F.subs(p0)
    G0 = [[[sp.diff(F[i, j], X[m]).subs(p0) for j in range(2)] for i in range(2)]
          for m in range(2)]
    D0 = (sp.diff(F, x, 2) + sp.diff(F, y, 2)).subs(p0)
    lap = lambda f: sp.diff(f, x, 2) + sp.diff(f, y, 2)          # noqa: E731
    frozen = (sum(F0[i, j] * sp.diff(lap(psi), X[i], X[j]) for i in range(2) for j in range(2))
              + 2 * sum(G0[m][i][j] * sp.diff(psi, X[m], X[i], X[j]) for m in range(2)
                        for i in range(2) for j in range(2))
              + sum(D0[i, j] * sp.diff(psi, X[i], X[j]) for i in range(2) for j in range(2)))
    value = complex(sp.N((frozen / psi).subs(p0)))
    a, b, c = _forms(np.array(F0, float)[None], np.array(D0, float)[None],
                     np.array(G0, float)[None], np.array([th]))
    expected = s ** 2 * (a[0, 0] * s ** 2 - 2j * b[0, 0] * s - c[0, 0])
    assert value == pytest.approx(expected, rel=1e-12)


def test_the_solver_accepts_exactly_what_the_verdict_accepts(tmp_path, monkeypatch):
    """λmin/λmax = 5e-10: elliptic at the case's tolerance 1e-10 and solved (also when the
    verdict is read back from the stage cache), degenerate and refused at the default 1e-9;
    the backend never judges the fabric by another tolerance than the verdict's."""
    from workbench.continuum import equation_type

    monkeypatch.setenv("STRESSGEO_CACHE_DIR", str(tmp_path))
    c = case({"Fxx": "1", "Fyy": "5e-10*(1 + 0.1*x)"}, solver={"backend": "fd", "h": 0.1},
             loading={"kind": "uniform", "stress": {"xx": 1.0, "yy": 1.0, "xy": 0.0}},
             verdict={"definite_tolerance": 1e-10})
    for _ in range(2):
        res = run_case(load_case(c), write=False, cache=True)
        assert res.ok, res.error
        assert res.classification.verdict == "elliptic"
        assert res.classification.numbers["principal_symbol"]["warning"]
        assert res.errors["sigma_l2_rel"] < 1e-10
        equation_type._MEMO.clear()     # as in a new process: the cached verdict decides
    c.pop("verdict")
    res = run_case(load_case(c), write=False, cache=True)
    assert not res.ok and res.classification.verdict == "degenerate"
    assert res.classification.numbers["reasons"][0] in str(res.error)
