import numpy as np
import pytest
import sympy as sp

from workbench.errors import ExpressionError
from workbench.fields.expressions import ScalarField, X, Y, parse


def test_values_match_numpy():
    f = ScalarField.parse("exp(0.5*x)*cos(y) + x**2*y - sqrt(abs(x)) / (1 + tanh(y)) + pi*e")
    x = np.linspace(-1, 2, 7)
    y = np.linspace(0, 1, 7)
    ref = np.exp(0.5 * x) * np.cos(y) + x**2 * y - np.sqrt(np.abs(x)) / (1 + np.tanh(y)) \
        + np.pi * np.e
    np.testing.assert_allclose(f(x, y), ref, rtol=1e-14)


def test_constants_broadcast_and_numbers_pass():
    assert ScalarField.parse("0.6")(np.zeros(5), np.ones(5)).shape == (5,)
    assert parse(2) == 2 and parse(0.5) == sp.Float(0.5)


def test_exact_derivatives():
    f = ScalarField.parse("sin(x)*y**3")
    assert sp.simplify(f.diff("x", "y").expr - 3 * sp.cos(X) * Y**2) == 0


@pytest.mark.parametrize("text, fragment", [
    ("__import__('os')", "function '__import__' is not allowed"),
    ("x.real", "attribute access"),
    ("().__class__", "attribute access"),
    ("os", "unknown name 'os'"),
    ("z + 1", "unknown name 'z'"),
    ("x ^ 2", "write powers as **"),
    ("[1, 2][0]", "is not an arithmetic expression"),
    ("lambda: 1", "is not an arithmetic expression"),
    ("sin(x=1)", "keyword arguments"),
    ("'text'", "is not a number"),
    ("1 +", "syntax error"),
    ("x if y else 1", "is not an arithmetic expression"),
    ("exp(1, 2)", "expression 'exp(1, 2)'"),
])
def test_rejected_expressions_say_why(text, fragment):
    with pytest.raises(ExpressionError) as info:
        parse(text)
    msg = str(info.value)
    assert fragment in msg
    assert text in msg


def test_theta_only_where_allowed():
    with pytest.raises(ExpressionError, match="unknown name 'theta'"):
        parse("cos(theta)")
    assert parse("cos(theta)", ("x", "y", "theta")).free_symbols
