"""One error path: any failure in any stage becomes a workbench error with its stage.

Input problems keep their own error (exit status 2); anything else that escapes a stage (a
library's exception, a bug) becomes a :class:`ComputationError` naming the stage (exit
status 1), with the original exception kept as its cause for ``--debug``.
"""

from __future__ import annotations

from workbench.errors import ComputationError, StressgeoError, abbreviate


def as_workbench_error(exc: BaseException, stage: str,
                       component: str | None = None) -> StressgeoError:
    """The workbench error that reports exc, raised in the given stage (by ``component``,
    "backend 'fd'", when a plugin ran it)."""
    if isinstance(exc, StressgeoError):
        return exc
    if isinstance(exc, MemoryError):
        err = ComputationError(f"stage {stage!r} ran out of memory; reduce the problem size "
                               "(a coarser h, fewer grains)")
    elif isinstance(exc, RecursionError):
        err = ComputationError(f"stage {stage!r} failed: an expression or structure is nested "
                               "too deeply to process")
    else:
        what = abbreviate(str(exc).strip().splitlines()[0] if str(exc).strip() else "", 160)
        where = f"in {component}: " if component else ""
        err = ComputationError(f"stage {stage!r} failed: {type(exc).__name__}"
                               f"{': ' + what if what else ''} ({where}a bug or an "
                               "unsupported input; run with --debug for the traceback)")
    err.__cause__ = exc
    return err


def failure_fields(error: StressgeoError | None, stage: str | None) -> dict:
    """The report's description of a failure: stage, message, kind and exit status."""
    if error is None:
        return {"stage": None, "error": None}
    return {"stage": stage, "error": str(error), "error_type": type(error).__name__,
            "exit_code": error.exit_code}
