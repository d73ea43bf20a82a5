"""Symbolic fields that travel without sympy: how a ScalarField is pickled.

A field is stored as the case-file expression text of its sympy form (printed here in the
grammar that workbench.fields.expressions reads, so restoring it is the same safe ast walk as
reading a case file) together with the pickled sympy form itself. Restored, it evaluates
through the numeric walk at once and loads sympy only if someone asks for its exact form or a
derivative. An expression the grammar cannot say (a delta function, say) is stored symbolic
only and restored through sympy.
"""

from __future__ import annotations

import pickle
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import sympy as sp

_NAMES = {"sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos",
          "atan": "atan", "atan2": "atan2", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh",
          "exp": "exp", "log": "log", "Abs": "abs", "sign": "sign", "Min": "min", "Max": "max"}


class Unprintable(ValueError):
    """The expression uses something the case-file grammar has no word for."""


def to_text(e: sp.Expr) -> str:
    """The expression in the case-file grammar (numbers printed to full precision)."""
    import sympy as sp

    if e.is_Integer:
        return f"({int(e)})"
    if e.is_Number:
        if not e.is_real:
            raise Unprintable(str(e))
        return f"({float(e)!r})"
    if e is sp.pi:
        return "pi"
    if e is sp.E:
        return "e"
    if e.is_Symbol:
        if e.name not in ("x", "y", "theta"):
            raise Unprintable(e.name)
        return e.name
    if e.is_Add:
        return "(" + " + ".join(to_text(a) for a in e.args) + ")"
    if e.is_Mul:
        return "(" + " * ".join(to_text(a) for a in e.args) + ")"
    if e.is_Pow:
        return f"({to_text(e.base)} ** {to_text(e.exp)})"
    if isinstance(e, sp.Heaviside) and (len(e.args) == 1 or e.args[1] == sp.Rational(1, 2)):
        return f"heaviside({to_text(e.args[0])})"
    name = _NAMES.get(type(e).__name__)
    if name is None:
        raise Unprintable(type(e).__name__)
    return f"{name}(" + ", ".join(to_text(a) for a in e.args) + ")"


def field_state(expr) -> tuple[str | None, bytes]:
    """What pickle stores for a ScalarField: its case-grammar text (None when it has none)
    and the pickled sympy form (restored by workbench.fields.expressions)."""
    blob = pickle.dumps(expr)
    try:
        text = to_text(expr)
    except Unprintable:
        text = None
    return text, blob
