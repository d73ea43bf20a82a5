"""The fast paths give the answers of the direct computations they replace: tiled kernel sums
against an all-pairs sum, crossing candidates against all pairs, numeric expressions against
sympy, and a pickled symbolic field against the original; and a case without symbolic work
never imports sympy."""

from __future__ import annotations

import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import sympy as sp

from tests.conftest import ROOT
from workbench.fields.expressions import ScalarField, numeric, parse
from workbench.fields.polynomial import Polynomial
from workbench.geometry.periodic import PeriodicBox
from workbench.grains.coarse_grain import SmoothField, make_kernel
from workbench.grains.network import find_crossings


def _all_pairs(field: SmoothField, pts: np.ndarray, L=None):
    """Kernel sums over every (point, site) pair, minimum images on a periodic box."""
    d = pts[:, None, :] - field.sites[None, :, :]
    if L is not None:
        d = d - L * np.round(d / L)
    n, m = d.shape[:2]
    W, G, Lap = field.kernel.terms(d.reshape(-1, 2))
    W, G, Lap = W.reshape(n, m), G.reshape(n, m, 2), Lap.reshape(n, m)
    v = np.column_stack([field.weights, field.values])
    return W @ v, np.einsum("nmd,mk->nkd", G, v), Lap @ v


@pytest.mark.parametrize("kernel", ["gaussian", "lucy"])
@pytest.mark.parametrize("periodic", [(False, False), (True, True), (True, False)])
def test_tiled_kernel_sums_equal_all_pairs(kernel, periodic):
    rng = np.random.default_rng(7)
    sites = rng.random((1500, 2)) * [30.0, 20.0]
    f = SmoothField(sites, rng.standard_normal((1500, 3)), 1 + rng.random(1500),
                    make_kernel(kernel, 1.7), box=(0, 0, 30.0, 20.0), periodic=periodic,
                    block_size=4096)
    pts = rng.random((700, 2)) * [34.0, 24.0] - 2.0
    if not any(periodic):
        pts = np.clip(pts, 4.0, 16.0)
    L = None if not any(periodic) else np.where(periodic, [30.0, 20.0], np.inf)
    if L is not None:
        L = np.where(np.isfinite(L), L, 1e300)
    A, gA, lA, B, gB, lB = f.sums(pts)
    S, G, Lap = _all_pairs(f, pts, L)
    scale = np.abs(S).max(), np.abs(G).max(), np.abs(Lap).max()
    np.testing.assert_allclose(B, S[:, 0], atol=1e-13 * scale[0])
    np.testing.assert_allclose(A, S[:, 1:], atol=1e-13 * scale[0])
    np.testing.assert_allclose(gB, G[:, 0], atol=1e-13 * scale[1])
    np.testing.assert_allclose(gA, G[:, 1:], atol=1e-13 * scale[1])
    np.testing.assert_allclose(lB, Lap[:, 0], atol=1e-13 * scale[2])
    np.testing.assert_allclose(lA, Lap[:, 1:], atol=1e-13 * scale[2])
    # values alone: the same numerator and denominator (the values are signed, so a quotient
    # near zero is a cancellation: absolute to the field's scale, as the sums above)
    ratio = S[:, 1:] / S[:, :1]
    np.testing.assert_allclose(f.value(pts), ratio, rtol=1e-12, atol=1e-12 * np.abs(ratio).max())


def _crossings_all_pairs(p, b, i, j, box):
    n = len(p)
    a, c = np.triu_indices(n, 1)
    shared = (i[a] == i[c]) | (i[a] == j[c]) | (j[a] == i[c]) | (j[a] == j[c])
    a, c = a[~shared], c[~shared]
    mid = p + 0.5 * b
    d = mid[c] - mid[a]
    if box is not None:
        d = box.minimum_image(d)
    q = mid[a] + d - 0.5 * b[c]
    r, s = b[a], b[c]
    qp = q - p[a]
    den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / den
        u = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / den
    eps = 1e-9
    hit = (np.abs(den) > 1e-300) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)
    return {(int(x), int(y)) for x, y in zip(a[hit], c[hit], strict=True)}


@pytest.mark.parametrize("periodic", [False, True])
def test_crossings_equal_all_pairs(periodic):
    rng = np.random.default_rng(11)
    n = 1200
    p = rng.random((n, 2)) * 40.0
    ang = rng.random(n) * 2 * np.pi
    length = rng.gamma(2.0, 0.5, n)
    length[:15] *= 10          # a few long ones, far beyond twice the median
    b = np.stack([np.cos(ang), np.sin(ang)], 1) * length[:, None]
    i, j = np.arange(n), np.arange(n, 2 * n)
    box = PeriodicBox.from_box((0, 0, 40.0, 40.0), (True, True)) if periodic else None
    got = find_crossings(p, b, i, j, box)
    assert {tuple(map(int, r)) for r in got} == _crossings_all_pairs(p, b, i, j, box)
    assert len(got) > 100
    assert np.all(np.diff(got[:, 0] * n + got[:, 1]) > 0)   # sorted, no duplicates


EXPRESSIONS = ["exp(0.5*x)*cos(y) + x**2*y", "sqrt(abs(x)) / (1 + tanh(y)) + pi*e",
               "heaviside(x - 0.3) * min(x, y, 0.5) - max(x, 2*y)", "atan2(y, x + 3) + sign(x)",
               "log(2 + sin(x)) ** 1.5 - asin(y / 2) + cosh(x) / 7", "2", "-(1 + 2) ** 2"]


@pytest.mark.parametrize("text", EXPRESSIONS)
def test_numeric_form_matches_sympy(text):
    x = np.linspace(-1.0, 2.0, 31)
    y = np.linspace(-0.9, 1.2, 31)
    num = numeric(text)(x=x, y=y)
    ref = ScalarField.parse(text)(x, y)
    np.testing.assert_allclose(num, ref, rtol=1e-14, atol=1e-14)


def test_numeric_form_finds_the_switches():
    f = numeric("heaviside(x - 0.25) + abs(y) * min(x, 1)")
    x = np.array([0.0, 0.5])
    got = sorted(tuple(s(x=x, y=x + 1)) for s in f.switches)
    assert got == sorted([(-0.25, 0.25), (1.0, 1.5), (-1.0, -0.5)])


def test_polynomial_values_and_derivatives_match_sympy():
    P = Polynomial({(2, 0): 0.5, (1, 1): -0.3, (0, 2): 1.5, (0, 0): 2.0, (3, 1): 0.7})
    e = parse("0.5*x**2 - 0.3*x*y + 1.5*y**2 + 2 + 0.7*x**3*y")
    x, y = np.linspace(-1, 2, 9), np.linspace(0, 3, 9)
    for wrt in [(), ("x",), ("y",), ("x", "x"), ("x", "y"), ("y", "y"), ("x", "x", "y")]:
        ref = ScalarField(e).diff(*wrt) if wrt else ScalarField(e)
        np.testing.assert_allclose(P.diff(*wrt)(x, y), ref(x, y), rtol=1e-14, atol=1e-14)
    assert sp.simplify(P.expr - e) == 0
    assert Polynomial({(0, 0): 3.0}).is_constant and not P.is_constant


@pytest.mark.parametrize("text", EXPRESSIONS[:5])
def test_a_pickled_field_comes_back_with_the_same_values(text):
    f = ScalarField.parse(text)
    g = pickle.loads(pickle.dumps(f))
    x = np.linspace(-1.0, 2.0, 31)
    y = np.linspace(-0.9, 1.2, 31)
    np.testing.assert_allclose(g(x, y), f(x, y), rtol=1e-14, atol=1e-14)
    assert g.expr == f.expr and g == f


def test_a_field_the_grammar_cannot_say_is_pickled_symbolically():
    x = sp.Symbol("x", real=True)
    f = ScalarField(sp.exp(x) + sp.floor(3 * x))   # floor: not in the case grammar
    g = pickle.loads(pickle.dumps(f))
    assert g.expr == f.expr
    assert np.allclose(g(np.array([0.5]), np.array([0.0])), f(np.array([0.5]), np.array([0.0])))


def _child(code: str) -> str:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], check=True,
                          capture_output=True, text=True, cwd=ROOT).stdout


def test_no_sympy_without_symbolic_work(tmp_path):
    out = _child(f"""
        import sys
        from workbench import run_case
        r = run_case("cases/uniform-compression.toml", out={str(tmp_path)!r}, cache=False)
        assert r.ok and r.errors["sigma_l2_rel"] < 1e-9, r.error
        print(sorted(m for m in ("sympy", "scipy.spatial", "scipy.interpolate")
                     if m in sys.modules))
    """)
    assert out.strip().splitlines()[-1] == "[]"


def test_a_restored_field_needs_no_sympy(tmp_path):
    blob = tmp_path / "f.pickle"
    f = ScalarField.parse("exp(0.5*x)*cos(y) + x**2*y")
    blob.write_bytes(pickle.dumps(f))
    out = _child(f"""
        import pickle, sys
        import numpy as np
        g = pickle.loads(open({str(blob)!r}, "rb").read())
        print(float(g(np.array([0.3]), np.array([0.7]))[0]), "sympy" in sys.modules)
    """)
    value, loaded = out.split()
    assert float(value) == pytest.approx(float(f(np.array([0.3]), np.array([0.7]))[0]),
                                         rel=1e-15)
    assert loaded == "False"
