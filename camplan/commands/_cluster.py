"""`--workers N` and `--scheduler ADDRESS`: the Dask cluster a command's builds run on."""

from __future__ import annotations

from contextlib import ExitStack
from typing import Annotated, Any

import typer

from camplan.commands._common import fail

WorkersOption = Annotated[int | None, typer.Option(
    "--workers", help="run on a local Dask cluster of N worker processes")]
SchedulerOption = Annotated[str | None, typer.Option(
    "--scheduler", help="run on the existing Dask cluster at ADDRESS (e.g. tcp://host:8786)")]


def check_cluster_options(workers: int | None, scheduler: str | None) -> None:
    """Refuse contradictory or impossible cluster options (exit 2), before any work."""
    if workers is not None and scheduler is not None:
        fail("--scheduler: give --workers or --scheduler, not both")
    if workers is not None and workers < 1:
        fail(f"--workers: must be at least 1, got {workers}")


def open_cluster(ctx: typer.Context, workers: int | None, scheduler: str | None) -> Any | None:
    """A Dask client for the options (None for neither), closed when the command ends.

    Bad options fail with exit status 2 before anything is computed."""
    from camplan.visibility.cluster import client_from_options

    check_cluster_options(workers, scheduler)
    if workers is None and scheduler is None:
        return None
    stack = ExitStack()
    try:
        client = stack.enter_context(client_from_options(workers, scheduler))
    except (OSError, TimeoutError, ValueError) as error:
        stack.close()
        fail(f"--scheduler: cannot use the cluster at {scheduler} ({error})")
    ctx.call_on_close(stack.close)
    return client
