"""A formula's syntax tree, checked before anything walks it: the type, length, size of
constants and nesting limits (:mod:`workbench.fields.limits`), with long sums rebalanced so
that their depth is log n."""

from __future__ import annotations

import ast
import math

from workbench.errors import ExpressionError, abbreviate
from workbench.fields.limits import MAX_CONSTANT, MAX_LENGTH, check_shape


def checked_tree(text: str | float | int) -> ast.Expression:
    """The syntax tree, after the type, size and nesting limits."""
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise ExpressionError(f"expression {text!r}: expected a number or a string")
    if isinstance(text, float) and not math.isfinite(text):
        raise ExpressionError(f"expression {text!r}: expected a finite number")
    if not isinstance(text, str):
        if abs(text) > MAX_CONSTANT:
            raise ExpressionError(f"expression {abbreviate(repr(text))}: the number is too "
                                  f"large (at most {MAX_CONSTANT:g})")
        return ast.Expression(ast.Constant(text))
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression {abbreviate(text)!r}: longer than MAX_LENGTH = "
                              f"{MAX_LENGTH:,} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"expression {abbreviate(text)!r}: syntax error "
                              f"({exc.msg})") from None
    except (RecursionError, MemoryError, ValueError):
        raise ExpressionError(f"expression {abbreviate(text)!r}: nested too deeply") from None
    tree = ast.fix_missing_locations(_Balanced().visit(tree))
    check_shape(tree, text)
    return tree


class _Balanced(ast.NodeTransformer):
    """Long sums (a + b - c + ...) as balanced trees: Python parses a sum of n terms as n
    nested additions, which the depth limit and the recursive builds would refuse for the
    hundreds of terms of an expanded manufactured source; balanced, its depth is log2 n.
    a - b becomes a + (-b) (the same number in floating point)."""

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        chain, cur = [], node
        while isinstance(cur, ast.BinOp) and isinstance(cur.op, ast.Add | ast.Sub):
            chain.append(cur)
            cur = cur.left
        if len(chain) < 8:   # short sums (and every other operation) as written
            return self.generic_visit(node)
        terms = [self.visit(cur)]
        for link in reversed(chain):
            right = self.visit(link.right)
            terms.append(ast.UnaryOp(ast.USub(), right) if isinstance(link.op, ast.Sub)
                         else right)
        return _sum(terms)


def _sum(terms: list[ast.AST]) -> ast.AST:
    if len(terms) == 1:
        return terms[0]
    mid = len(terms) // 2
    return ast.BinOp(_sum(terms[:mid]), ast.Add(), _sum(terms[mid:]))
