"""Errors a user can act on.

Every error the workbench raises for bad input or a failed computation derives from
:class:`StressgeoError`; the CLI prints its message alone (no traceback unless --debug) and
exits with the error's ``exit_code``: 2 for a problem with an input (a case, a packing file, a
domain file, an output folder), 1 for a failure of the computation. Messages name the file,
the key and what was expected, so the user can fix the input.
"""

from __future__ import annotations

#: exit status of the CLI for an input problem and for a failed computation
EXIT_INPUT, EXIT_COMPUTATION = 2, 1


class StressgeoError(Exception):
    """Base class of all user-facing errors; an input problem unless a subclass says not."""

    exit_code: int = EXIT_INPUT


def abbreviate(text: str, limit: int = 60) -> str:
    """A long text (an expression, a file line) shortened for a one-line message."""
    text = str(text)
    if len(text) <= limit:
        return text
    keep = limit - 16
    return f"{text[:keep]}...{text[-10:]} ({len(text)} characters)"


class CaseError(StressgeoError):
    """A case file (or dict) is malformed: unknown key, wrong type, bad value."""

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        self.file = file
        self.key = key
        self.detail = message
        where = file or "<case>"
        if key:
            where += ": " + format_key(key)
        super().__init__(f"{where}: {message}")

    def __reduce__(self):
        # a CaseError raised in a child process (meshing under its time limit) comes back
        # with its file and key, not with its message as the detail
        return (_case_error, (type(self), self.detail, self.file, self.key))


def _case_error(cls, detail, file, key):
    return cls(detail, file=file, key=key)


def format_key(key: str) -> str:
    """'loading.top.tx' -> '[loading.top] tx'; 'domain' -> '[domain]'."""
    section, _, leaf = key.rpartition(".")
    return f"[{section}] {leaf}" if section else f"[{leaf}]"


class ExpressionError(StressgeoError):
    """An expression string is not a permitted arithmetic expression."""


class LoadingError(StressgeoError):
    """Boundary loads are inconsistent (for example not in equilibrium)."""


class FabricError(StressgeoError):
    """A fabric field cannot be used as asked (for example it is not definite)."""


class SolverError(StressgeoError):
    """A continuum backend failed: singular system, no convergence, residual too large."""

    exit_code = EXIT_COMPUTATION


class ComputationError(StressgeoError):
    """A stage failed for a reason that is not the input's (an unexpected exception); the
    message names the stage, and ``--debug`` shows the traceback of the cause."""

    exit_code = EXIT_COMPUTATION


class OutputError(StressgeoError):
    """The output folder cannot take the run's files (a file, read-only, not creatable)."""


class SizeError(StressgeoError):
    """A case asks for more unknowns, grains or memory than the limits allow."""


class PackingError(StressgeoError):
    """A packing file or packing data is malformed."""


class PluginError(StressgeoError):
    """A plugin is missing, duplicated or misbehaves."""

    exit_code = EXIT_COMPUTATION


class ReportError(StressgeoError):
    """A folder of runs cannot be reported (no such folder, no report.json, unreadable): an
    input problem (exit 2)."""
