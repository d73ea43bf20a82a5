"""Bounds on the work an expression from a case file may cause: its size, its nesting, the
size of its constants, and the seconds of symbolic work done with it."""

from __future__ import annotations

import ast
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from workbench.errors import ExpressionError, abbreviate

#: characters of one expression: a manufactured source that sympy simplified for a graded
#: anisotropic fabric is a few kB; generated ones reach 20 kB
MAX_LENGTH = 32_000
#: syntax-tree nodes (each name, number, operator and call is one)
MAX_NODES = 40_000
MAX_DEPTH = 100
MAX_CALL_DEPTH = 8
MAX_CONSTANT = 1e300
MAX_EXPONENT = 1000
#: seconds of symbolic work (derivatives, manufactured sources) allowed for one case
SYMBOLIC_SECONDS = 20.0


def check_shape(tree: ast.AST, text: str) -> None:
    """Size and nesting limits, checked on the syntax tree before anything is built."""
    count, stack = 0, [(tree, 0, 0)]
    while stack:
        node, depth, calls = stack.pop()
        count += 1
        calls += isinstance(node, ast.Call)
        why = (f"more than MAX_NODES = {MAX_NODES:,} syntax-tree nodes (names, numbers, "
               "operators, calls)" if count > MAX_NODES else
               f"nested more than MAX_DEPTH = {MAX_DEPTH} levels deep" if depth > MAX_DEPTH
               else f"more than {MAX_CALL_DEPTH} nested function calls (MAX_CALL_DEPTH)"
               if calls > MAX_CALL_DEPTH else None)
        if why:
            raise ExpressionError(f"expression {abbreviate(text)!r}: {why}; simplify it")
        stack.extend((child, depth + 1, calls) for child in ast.iter_child_nodes(node))


class _OutOfTime(BaseException):
    pass


@contextmanager
def symbolic_budget(what: str, seconds: float | None = None) -> Iterator[None]:
    """Stop symbolic work on ``what`` that runs longer than ``seconds`` with an
    ExpressionError (a real-time alarm; in threads other than the main one, where alarms
    cannot be set, the size limits above are the only bound)."""
    seconds = SYMBOLIC_SECONDS if seconds is None else seconds
    usable = (threading.current_thread() is threading.main_thread()
              and hasattr(signal, "setitimer")
              and signal.getitimer(signal.ITIMER_REAL)[0] == 0)  # no alarm running already
    if not usable:
        yield
        return

    def stop(signum, frame):
        raise _OutOfTime  # not an Exception: library code that catches those lets it pass

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except _OutOfTime:
        raise ExpressionError(f"{what}: symbolic work took longer than {seconds:g} s; "
                              "simplify the expression") from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
