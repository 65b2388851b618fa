"""Progress bars: rich in a terminal or a notebook, silent when output is not interactive."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn


def interactive() -> bool:
    """True in a terminal or a Jupyter kernel (where rich renders a live widget)."""
    console = Console(stderr=True)
    return bool(console.is_terminal or console.is_jupyter)


@contextmanager
def progress_bar(total: int, description: str, enabled: bool | None = None) -> Iterator:
    """Yield an ``advance(n)`` callable; ``enabled=None`` shows the bar only when interactive."""
    show = interactive() if enabled is None else enabled
    if not show:
        yield lambda n=1: None
        return
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeRemainingColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as progress:
        task = progress.add_task(description, total=total)
        yield lambda n=1: progress.advance(task, n)
