"""Safe arithmetic expressions of the coordinates, for case files.

A case file can never execute code: an expression string is parsed with :mod:`ast` and
walked node by node; only numbers, the allowed variables, ``pi``, ``e``, the arithmetic
operators and a fixed list of elementary functions pass. The same walk builds either a
sympy expression (exact derivatives: manufactured sources, ∇·F and ΔF) or a vectorised numpy
function (values only). Validation and the numeric form need no sympy, so a case without
symbolic work never imports it; sympy loads on the first symbolic request, and the symbolic
forms are cached by the expression's text.

Both builds apply the same limits: an expression has at most MAX_LENGTH characters, MAX_NODES
syntax nodes, MAX_DEPTH levels of nesting and MAX_CALL_DEPTH nested function calls; a constant
(literal or a power of constants such as 9**9**9) may not exceed MAX_CONSTANT, a numeric
exponent of a variable term may not exceed MAX_EXPONENT, a constant part may not be infinite
or NaN (1/0, 0/0), and :func:`symbolic_budget` stops derivative and source computations that
run longer than a time budget.
"""

from __future__ import annotations

import ast
import cmath
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.errors import ExpressionError, abbreviate
from workbench.fields.limits import MAX_CONSTANT, MAX_EXPONENT, symbolic_budget
from workbench.fields.syntax import checked_tree as _tree

if TYPE_CHECKING:
    import sympy as sp


#: function name -> number of arguments (None: one or more)
ARITY: dict[str, int | None] = {
    "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1, "atan2": 2,
    "sinh": 1, "cosh": 1, "tanh": 1, "exp": 1, "log": 1, "sqrt": 1, "abs": 1,
    "sign": 1, "heaviside": 1, "min": None, "max": None,
}
FUNCTIONS = tuple(sorted(ARITY))
#: functions whose argument's sign change makes a load jump or kink
SWITCHES = ("heaviside", "abs", "sign", "min", "max")

_NUMPY_FUNCTIONS: dict[str, Callable[..., Any]] = {
    "sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos,
    "atan": np.arctan, "atan2": np.arctan2, "sinh": np.sinh, "cosh": np.cosh,
    "tanh": np.tanh, "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "abs": np.abs,
    "sign": np.sign, "heaviside": lambda a: np.heaviside(a, 0.5),
    "min": lambda *a: np.minimum.reduce(np.broadcast_arrays(*a)),
    "max": lambda *a: np.maximum.reduce(np.broadcast_arrays(*a)),
}


def _describe(node: ast.AST) -> str:
    try:
        return ast.unparse(node)
    except Exception:  # pragma: no cover - unparse handles every node ast.parse makes
        return type(node).__name__


class _Sympy:
    """Builds sympy expressions."""

    def __init__(self):
        import sympy as sp

        self.sp = sp
        self.functions = {
            "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos,
            "atan": sp.atan, "atan2": sp.atan2, "sinh": sp.sinh, "cosh": sp.cosh,
            "tanh": sp.tanh, "exp": sp.exp, "log": sp.log, "sqrt": sp.sqrt, "abs": sp.Abs,
            "sign": sp.sign, "heaviside": lambda a: sp.Heaviside(a, sp.Rational(1, 2)),
            "min": sp.Min, "max": sp.Max,
        }

    def number(self, v):
        return self.sp.Integer(v) if isinstance(v, int) else self.sp.Float(v)

    def value(self, a) -> complex | None:
        """The value of a constant part (None when it depends on a variable)."""
        return complex(a) if a.is_number else None

    def finite(self, a) -> bool:
        return not a.has(self.sp.nan, self.sp.zoo, self.sp.oo, -self.sp.oo)

    def variable(self, name):
        return symbols()[name]

    def constant(self, name):
        return self.sp.pi if name == "pi" else self.sp.E

    def binary(self, op, a, b):
        return {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b,
                ast.Div: lambda: a / b, ast.Pow: lambda: a**b}[op]()

    def negate(self, a):
        return -a

    def call(self, name, args):
        return self.functions[name](*args)


class _Numeric:
    """Builds numpy functions of a dict of variable arrays (constants are folded)."""

    @staticmethod
    def _lift(v):
        return v if callable(v) else (lambda env, v=v: v)

    @staticmethod
    def _fold(f, *args) -> float | complex:
        """A constant part's value; complex where the real one is NaN but the complex one is
        not ((-8)**(1/3), sqrt(-1), as sympy has them), so that a check names it complex."""
        with np.errstate(all="ignore"):
            try:
                out = f(*args)
                if not np.iscomplexobj(out) and np.isnan(out) \
                        and all(cmath.isfinite(complex(a)) for a in args):
                    z = f(*[np.complex128(a) for a in args])
                    if cmath.isfinite(complex(z)):
                        return complex(z)
            except TypeError:   # a function of a complex constant that has no complex form
                return math.nan
        return complex(out) if np.iscomplexobj(out) else float(out)

    def number(self, v):
        return float(v)

    def value(self, a) -> complex | None:
        return None if callable(a) else complex(a)

    def finite(self, a) -> bool:
        return callable(a) or cmath.isfinite(complex(a))

    def variable(self, name):
        return lambda env: env[name]

    def constant(self, name):
        return math.pi if name == "pi" else math.e

    def binary(self, op, a, b):
        f = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply,
             ast.Div: np.divide, ast.Pow: np.power}[op]
        if not callable(a) and not callable(b):
            return self._fold(f, a, b)
        if op is ast.Div and not callable(b) and b == 0:
            return math.inf   # x/0: not finite, as sympy's zoo*x
        fa, fb = self._lift(a), self._lift(b)
        return lambda env: f(fa(env), fb(env))

    def negate(self, a):
        if not callable(a):
            return -a
        return lambda env: -a(env)

    def call(self, name, args):
        f = _NUMPY_FUNCTIONS[name]
        if not any(callable(a) for a in args):
            return self._fold(f, *args)
        fs = [self._lift(a) for a in args]
        return lambda env: f(*[g(env) for g in fs])


_BINARY_OPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)


class _Walker:
    """Checks every node against the whitelist and builds the result with a builder."""

    def __init__(self, text: str, variables: Sequence[str], build, switches=None):
        self.text = text
        self.variables = tuple(variables)
        self.build = build
        self.switches = switches   # collects the arguments of switching functions

    def fail(self, why: str, hint: bool = True) -> ExpressionError:
        allowed = ", ".join(self.variables)
        rules = (f" (allowed: numbers, variables {allowed}, constants pi and e, + - * / **, "
                 f"and functions {', '.join(FUNCTIONS)})") if hint else ""
        return ExpressionError(f"expression {abbreviate(self.text)!r}: {why}{rules}")

    def power(self, base, exponent, node: ast.AST):
        """base**exponent, refusing constants too large to form (9**9**9) and huge exponents
        of variable terms, before either build computes them."""
        b, e = self.build, self.build.value(exponent)
        if e is not None:
            e = e.real if abs(e.imag) <= 1e-12 * max(1.0, abs(e.real)) else abs(e)
            v = b.value(base)
            if v is not None:
                size = e * math.log10(abs(v)) if abs(v) > 0 else 0.0
                if abs(size) > math.log10(MAX_CONSTANT):
                    raise self.fail(f"the constant {abbreviate(_describe(node), 40)!r} is too "
                                    f"{'large' if size > 0 else 'small'} (about "
                                    f"10^{size:.3g}; at most {MAX_CONSTANT:g} in magnitude)",
                                    hint=False)
            elif abs(e) > MAX_EXPONENT:
                raise self.fail(f"the exponent {e:g} in {abbreviate(_describe(node), 40)!r} is "
                                f"too large (at most {MAX_EXPONENT} in absolute value)",
                                hint=False)
        return b.binary(ast.Pow, base, exponent)

    def __call__(self, node: ast.AST):
        out = self._build(node)
        if not self.build.finite(out):
            raise ExpressionError(f"expression {abbreviate(self.text)!r}: is not finite (a "
                                  "division by zero or an infinite constant)")
        return out

    def _build(self, node: ast.AST):
        b = self.build
        if isinstance(node, ast.Expression):
            return self(node.body)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise self.fail(f"{node.value!r} is not a number")
            if not abs(node.value) <= MAX_CONSTANT:  # also catches 1e400 (inf)
                raise self.fail(f"a number is too large (at most {MAX_CONSTANT:g})",
                                hint=False)
            return b.number(node.value)
        if isinstance(node, ast.Name):
            if node.id in self.variables:
                return b.variable(node.id)
            if node.id in ("pi", "e"):
                return b.constant(node.id)
            raise self.fail(f"unknown name {node.id!r}")
        if isinstance(node, ast.BinOp):
            if not isinstance(node.op, _BINARY_OPS):
                hint = "; write powers as **" if isinstance(node.op, ast.BitXor) else ""
                raise self.fail(f"operator in {abbreviate(_describe(node), 40)!r} is not "
                                f"allowed{hint}")
            if isinstance(node.op, ast.Pow):
                return self.power(self(node.left), self(node.right), node)
            return b.binary(type(node.op), self(node.left), self(node.right))
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return b.negate(self(node.operand))
            if isinstance(node.op, ast.UAdd):
                return self(node.operand)
            raise self.fail(f"operator in {_describe(node)!r} is not allowed")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                raise self.fail(f"call {_describe(node)!r} is not allowed")
            name = node.func.id
            if name not in ARITY:
                raise self.fail(f"function {name!r} is not allowed")
            if node.keywords:
                raise self.fail(f"keyword arguments in {_describe(node)!r} are not allowed")
            n, want = len(node.args), ARITY[name]
            if (want is None and n < 1) or (want is not None and n != want):
                count = "one or more" if want is None else str(want)
                raise self.fail(f"{name} takes {count} argument{'s' if want != 1 else ''} "
                                f"({n} given)")
            args = [self(a) for a in node.args]
            if self.switches is not None and name in SWITCHES:
                self.switches += args if name not in ("min", "max") else \
                    [b.binary(ast.Sub, args[i], args[j]) for i in range(n)
                     for j in range(i + 1, n)]
            return b.call(name, args)
        if isinstance(node, ast.Attribute):
            raise self.fail(f"attribute access {_describe(node)!r} is not allowed")
        raise self.fail(f"{_describe(node)!r} is not an arithmetic expression")


def _key(text: str | float | int, variables: Sequence[str]):
    return (type(text).__name__, text, tuple(variables))


@lru_cache(maxsize=1024)
def _numeric(key):
    _, text, variables = key
    switches: list = []
    with np.errstate(all="ignore"):   # constants are folded: log(0) is -inf, not a warning
        f = _Walker(str(text), variables, _Numeric(), switches)(_tree(text))
    return f, tuple(switches)


def check(text: str | float | int, variables: Sequence[str] = ("x", "y")) -> None:
    """Raise ExpressionError unless ``text`` is an allowed expression in ``variables``."""
    _numeric(_key(text, variables))


def uses(text: str | float | int, name: str) -> bool:
    """Whether the expression names the variable ``name`` (anywhere in it)."""
    return any(isinstance(n, ast.Name) and n.id == name for n in ast.walk(_tree(text)))


@dataclass(frozen=True)
class NumericExpression:
    """The numpy form of an expression: ``value`` is a float when the expression uses no
    variable; ``switches`` (numeric expressions too) are the arguments whose sign change
    makes it jump or kink (of heaviside, abs, sign; differences of min and max arguments)."""

    value: Callable | float
    switches: tuple[NumericExpression, ...]
    variables: tuple[str, ...]

    @property
    def is_constant(self) -> bool:
        return not callable(self.value)

    def __call__(self, **arrays: np.ndarray) -> np.ndarray:
        """Values at arrays of the variables (broadcast together; extra names ignored)."""
        return _evaluate(self.value, arrays)


def _evaluate(f, arrays: dict) -> np.ndarray:
    shape = np.broadcast(*arrays.values()).shape if arrays else ()
    with np.errstate(all="ignore"):   # NaN and inf are validation's to name, not warnings
        out = f(arrays) if callable(f) else f
    return np.broadcast_to(np.asarray(out, dtype=float), shape).copy()


def numeric(text: str | float | int, variables: Sequence[str] = ("x", "y")
            ) -> NumericExpression:
    """The numpy form of an expression (no sympy), checked as ``parse`` checks it."""
    f, sw = _numeric(_key(text, variables))
    v = tuple(variables)
    return NumericExpression(f, tuple(NumericExpression(s, (), v) for s in sw), v)


@lru_cache(maxsize=1)
def symbols() -> dict[str, sp.Symbol]:
    """The sympy symbols x, y, theta, r (real)."""
    import sympy as sp

    x, y, theta, r = sp.symbols("x y theta r", real=True)
    return {"x": x, "y": y, "theta": theta, "r": r}


@lru_cache(maxsize=1024)
def _parse(key) -> sp.Expr:
    import sympy as sp

    _, text, variables = key
    check(text, variables)   # every limit, before any symbolic work
    if not isinstance(text, str):
        return sp.Float(text) if isinstance(text, float) else sp.Integer(text)
    try:
        with symbolic_budget(f"expression {abbreviate(text)!r}"):
            expr = sp.sympify(_Walker(text, variables, _Sympy())(_tree(text)))
    except TypeError as exc:  # pragma: no cover - arities are checked by the walk
        raise ExpressionError(f"expression {abbreviate(text)!r}: {exc}") from None
    if not _Sympy.finite(_Sympy(), expr):
        raise ExpressionError(f"expression {abbreviate(text)!r}: is not finite (a division "
                              "by zero or an infinite constant)")
    return expr


def parse(text: str | float | int, variables: Sequence[str] = ("x", "y")) -> sp.Expr:
    """Translate an expression string (or a plain number) into a sympy expression."""
    _tree(text)   # the type check, before anything is cached
    return _parse(_key(text, variables))


def _no_delta(arg, *order):
    return np.zeros_like(np.asarray(arg, dtype=float))


#: lambdify's modules: a DiracDelta (a derivative of abs, sign, heaviside, min, max) is zero
#: away from its kink; validation refuses a kink inside the domain (workbench.case.values)
NUMPY_MODULES = [{"DiracDelta": _no_delta}, "numpy"]


@lru_cache(maxsize=4096)
def _lambdify(expr: sp.Expr) -> Callable:
    import sympy as sp

    x, y = symbols()["x"], symbols()["y"]
    # common subexpressions evaluated once: a manufactured source f = Δ(F:∇∇ψ) repeats the
    # same exp/sin/cos products (aniso-square's: 6.5× faster at 10⁴ points, and quicker to
    # generate)
    return sp.lambdify((x, y), expr, modules=NUMPY_MODULES, cse=True)


@lru_cache(maxsize=4096)
def _diff(expr: sp.Expr, wrt: tuple[str, ...]) -> sp.Expr:
    import sympy as sp

    return sp.diff(expr, *[symbols()[w] for w in wrt])


class ScalarField:
    """A scalar function of (x, y): exact sympy form plus a vectorised numpy form (the
    numpy form of an expression is built once per process, whoever asks for it). Pickled,
    it travels as expression text and comes back without sympy (workbench.fields.portable)."""

    def __init__(self, expr: sp.Expr, _func: Callable | None = None):
        self._expr, self._blob = expr, None
        self._func = _func if _func is not None else _lambdify(expr)

    @classmethod
    def deferred(cls, form: NumericExpression, blob: bytes) -> ScalarField:
        """A field evaluated by ``form``, whose sympy form is unpickled from ``blob`` when
        first needed."""
        out = cls.__new__(cls)
        out._expr, out._blob = None, blob
        out._func = lambda x, y: form(x=x, y=y)
        return out

    @property
    def expr(self) -> sp.Expr:
        if self._expr is None:
            import pickle

            self._expr = pickle.loads(self._blob)
        return self._expr

    def __reduce__(self):
        from workbench.fields.portable import field_state

        return _restore_field, field_state(self.expr)

    def __eq__(self, other) -> bool:
        return isinstance(other, ScalarField) and self.expr == other.expr

    def __hash__(self) -> int:
        return hash(self.expr)

    def __repr__(self) -> str:
        return f"ScalarField({self.expr})"

    @classmethod
    def parse(cls, text: str | float) -> ScalarField:
        return cls(parse(text))

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.asarray(self._func(x, y), dtype=float)
        return np.broadcast_to(out, np.broadcast(x, y).shape).copy()

    def diff(self, *wrt: str) -> ScalarField:
        return ScalarField(_diff(self.expr, tuple(wrt)))

    @property
    def is_constant(self) -> bool:
        s = symbols()
        return not (self.expr.free_symbols & {s["x"], s["y"]})


def _restore_field(text: str | None, blob: bytes) -> ScalarField:
    """A ScalarField from its stored form: numeric at once, symbolic on request."""
    import pickle

    if text is None:
        return ScalarField(pickle.loads(blob))
    return ScalarField.deferred(numeric(text, ("x", "y")), blob)


def lambdify_xy(expr: sp.Expr) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """A numpy function of (x, y) for a sympy expression, broadcasting constants."""
    import sympy as sp

    return ScalarField(sp.sympify(expr))


def __getattr__(name: str):
    # X, Y, THETA, R and SYMBOLS: the sympy symbols, created when first asked for
    names = {"X": "x", "Y": "y", "THETA": "theta", "R": "r"}
    if name in names:
        return symbols()[names[name]]
    if name == "SYMBOLS":
        return symbols()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
