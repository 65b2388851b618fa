"""The CLI's promises, kept in one place: how a failure becomes one line and an exit status,
and how Ctrl-C stops a stage.

Exit status: 0 done; 1 the problem is proven infeasible; 2 bad input (``camplan: FILE-OR-
OPTION: FIELD: PROBLEM``, raised before any compute, nothing written); 3 an internal error
(one line; ``--debug`` shows the traceback); 130 stopped by Ctrl-C (nothing written).
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import click
import typer
from typer.core import TyperGroup

from camplan import interrupt
from camplan.errors import InfeasibleError, InputError, NoAnswerError

T = TypeVar("T")

#: Seconds a solver gets, after Ctrl-C, to return its incumbent before the CLI stops anyway.
SOLVER_GRACE = 0.5
#: Seconds between two looks at a running stage (bounds the reaction time to Ctrl-C).
POLL = 0.05


class State:
    """Process-wide CLI options: ``--debug``."""

    debug = False


def echo_line(text: str) -> None:
    """One line on stderr, ``camplan: `` in front."""
    typer.echo(f"camplan: {' '.join(str(text).split())}", err=True)


def _usage_line(error: click.UsageError) -> str:
    message = error.format_message().rstrip(".")
    if isinstance(error, click.BadParameter) and error.param is not None:
        hint = error.param.get_error_hint(error.ctx) if error.ctx else error.param.name
        name = hint.split(" / ")[0].strip("'\"")
        message = message.split(": ", 1)[-1] if message.startswith("Invalid value") else message
        return f"{name}: {message}"
    if isinstance(error, click.NoSuchOption):
        return f"{error.option_name}: no such option" + (
            f" (did you mean {', '.join(error.possibilities)}?)" if error.possibilities else "")
    command = error.ctx.command_path if error.ctx is not None else "camplan"
    return f"{command}: {message}"


class CamplanGroup(TyperGroup):
    """The app's command group: every exception leaves as one line and an exit status."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             **extra: Any) -> Any:
        code = self.run(args, prog_name, complete_var, **extra)
        if standalone_mode:
            sys.exit(code)
        return code

    def run(self, args, prog_name, complete_var, **extra) -> int:
        State.debug = False
        interrupt.clear()
        try:
            with interrupt.stop_on_sigint():
                code = super().main(args, prog_name or "camplan", complete_var,
                                    standalone_mode=False, **extra)
            return int(code or 0)
        except InputError as error:
            echo_line(str(error))
            return 2
        except InfeasibleError as error:
            echo_line(str(error))
            return 1
        except NoAnswerError as error:
            echo_line(str(error))
            return 3
        except click.UsageError as error:
            echo_line(_usage_line(error))
            return 2
        except click.exceptions.Exit as error:
            return error.exit_code
        except click.Abort:
            echo_line("interrupted (Ctrl-C); nothing written")
            return 130
        except Exception as error:
            if State.debug:
                raise
            if isinstance(error, OSError) and error.filename is not None:
                echo_line(f"{error.filename}: {error.strerror or error}")
                return 2
            first = (str(error).strip().splitlines() or [""])[0]
            echo_line(f"internal error: {type(error).__name__}: {first} (rerun with --debug "
                      f"for the traceback)")
            return 3

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            echo_line("interrupted (Ctrl-C); nothing written")
            raise typer.Exit(130) from None


def run_stage(work: Callable[[], T], keeps_result: bool = False) -> T:
    """Run ``work`` in a worker thread so that Ctrl-C is seen within `POLL` seconds.

    On Ctrl-C a stage with nothing to keep is abandoned at once (`interrupt.Interrupted`); a
    stage that ``keeps_result`` (a solve) gets `SOLVER_GRACE` seconds to return its
    incumbent, which is then returned (the caller sees `interrupt.requested()`).
    """
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = work()
        except BaseException as error:  # handed to the main thread
            box["error"] = error

    worker = threading.Thread(target=target, name="camplan-stage", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(POLL)
        if interrupt.requested():
            if keeps_result:
                worker.join(SOLVER_GRACE)
            if not keeps_result or worker.is_alive():
                raise interrupt.Interrupted("stopped on request (Ctrl-C)")
    if "error" in box:
        raise box["error"]
    return box["value"]


def exit_now(code: int) -> None:
    """End the process with ``code`` without waiting for abandoned stage threads."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
