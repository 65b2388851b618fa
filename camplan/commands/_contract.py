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
import warnings
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import typer
from typer._click import exceptions as click  # typer vendors click; these are its errors
from typer.core import TyperGroup

from camplan import interrupt
from camplan.errors import InfeasibleError, InputError, NoAnswerError

T = TypeVar("T")

#: Seconds a solver gets, after Ctrl-C, to return its incumbent before the CLI stops anyway.
SOLVER_GRACE = 0.5
#: Seconds between two looks at a running stage (bounds the reaction time to Ctrl-C).
POLL = 0.05


class State:
    """Process-wide CLI options: ``--debug``; ``quiet`` (a command's ``--json``) silences
    progress lines."""

    debug = False
    quiet = False


def progress_line(text: str) -> None:
    """A progress line on stderr (indented, so it never reads as an error); quiet under
    --json."""
    if not State.quiet:
        typer.echo(f"  {text}", err=True)


def echo_line(text: str) -> None:
    """One line on stderr, ``camplan: `` in front."""
    typer.echo(f"camplan: {' '.join(str(text).split())}", err=True)


def _usage_line(error: Exception) -> str:
    message = error.format_message().rstrip(".")
    if isinstance(error, click.MissingParameter):
        return f"{_usage_name(error.param)}: missing"
    if isinstance(error, click.BadParameter) and error.param is not None:
        name = _usage_name(error.param)
        message = message.split(": ", 1)[-1] if message.startswith("Invalid value") else message
        return f"{name}: {message}"
    if isinstance(error, click.NoSuchOption):
        return f"{error.option_name}: no such option" + (
            f" (did you mean {', '.join(error.possibilities)}?)" if error.possibilities else "")
    if message.startswith("No such command"):
        return f"COMMAND: {message[0].lower()}{message[1:]} (see camplan --help)"
    command = error.ctx.command_path if error.ctx is not None else "camplan"
    return f"{command.removeprefix('camplan').strip() or 'camplan'}: {message}"


def _usage_name(param: Any) -> str:
    if param is None:
        return "camplan"
    if getattr(param, "param_type_name", "") == "option":
        return max(param.opts, key=len)
    return param.metavar or param.name.upper()


def _plain_help(command: Any, ctx: Any = None) -> Any:
    """Help without raw type tags (``<path>``, ``<bool>``, ``[x>=1]``): an option shows its
    metavar (N, DIR, …) and says its range in its help text."""
    params = list(getattr(command, "params", ()))
    if command is not None and ctx is not None:
        params.append(command.get_help_option(ctx))
    for param in filter(None, params):
        metavar = param.metavar if getattr(param, "param_type_name", "") == "option" else None
        param.display_type_rich = lambda ctx=None, shown=metavar: shown
        param._get_number_range_help_str = lambda: None
    return command


class CamplanGroup(TyperGroup):
    """The app's command group: every exception leaves as one line and an exit status."""

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        return _plain_help(super().get_command(ctx, cmd_name), ctx)

    def format_help(self, ctx: Any, formatter: Any) -> None:
        _plain_help(self, ctx)
        return super().format_help(ctx, formatter)

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             **extra: Any) -> Any:
        code = self.run(args, prog_name, complete_var, **extra)
        if standalone_mode:
            sys.exit(code)
        return code

    def run(self, args, prog_name, complete_var, **extra) -> int:
        State.debug = State.quiet = False
        interrupt.clear()
        try:
            return self._run(args, prog_name, complete_var, **extra)
        finally:
            interrupt.clear()  # a later run in this process starts afresh

    def _run(self, args, prog_name, complete_var, **extra) -> int:
        try:
            with interrupt.stop_on_sigint(), warnings.catch_warnings():
                if "--debug" not in (args or sys.argv[1:]):  # library noise is not ours
                    warnings.simplefilter("ignore")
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
        except click.NoArgsIsHelpError as error:
            typer.echo(error.format_message())  # the message is the help text
            return 0
        except click.UsageError as error:
            echo_line(_usage_line(error))
            return 2
        except typer.Exit as error:
            return error.exit_code
        except SystemExit as error:  # typer's own exits (a closed pipe)
            return error.code if isinstance(error.code, int) else 1
        except typer.Abort:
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

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except interrupt.Interrupted as error:
            echo_line(str(error))
            raise typer.Exit(130) from None
        except KeyboardInterrupt:
            echo_line("interrupted (Ctrl-C); nothing written")
            raise typer.Exit(130) from None


def run_stage(work: Callable[[], T], keeps_result: bool = False, stage: str = "") -> T:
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
                raise interrupt.Interrupted(
                    f"interrupted (Ctrl-C){' during ' + stage if stage else ''}"
                    f"{'; the solver kept no incumbent' if keeps_result else ''}; "
                    f"nothing written")
    if "error" in box:
        raise box["error"]
    return box["value"]


def exit_now(code: int) -> None:
    """End the process with ``code`` without waiting for abandoned stage threads."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
