"""Progress on the terminal while a run's stages work: a status line naming the stage and the
seconds so far (rich), shown only when stderr is a terminal, so logs and pipes stay clean."""

from __future__ import annotations

import sys
from contextlib import contextmanager


@contextmanager
def stage_status(enabled: bool | None = None):
    """Yield a hook ``(stage name) -> None`` that shows the running stage; a no-op when not on
    a terminal (or ``enabled`` is False)."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        yield lambda name: None
        return
    from rich.console import Console

    console = Console(stderr=True)
    with console.status("starting") as status:
        yield lambda name: status.update(f"[bold]{name}[/bold] …")


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


class _RichBar:
    def __init__(self, total: int, initial: int, label: str):
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._p = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(),
                           TimeElapsedColumn(), TimeRemainingColumn(),
                           console=Console(stderr=True))
        self._p.start()
        self._task = self._p.add_task(label, total=total, completed=initial)

    def update(self, n: int = 1) -> None:
        self._p.advance(self._task, n)

    def close(self) -> None:
        self._p.stop()


def count_bar(total: int, initial: int = 0, label: str = "", enabled: bool | None = None):
    """A progress bar over ``total`` items (update(n), close()) on a terminal; silent
    otherwise (logs, pipes, CI)."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    return _RichBar(total, initial, label) if enabled else _NoBar()
