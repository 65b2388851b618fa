"""The ``camplan`` command line: the Typer app, its global options and its entry point.

Each command lives in its own module of `camplan.commands` and registers itself here. How
failures become one line and an exit status (0 done, 1 proven infeasible, 2 bad input, 3
internal error, 130 Ctrl-C) is `camplan.commands._contract`. ``--json`` prints a machine-
readable summary on stdout. Result folders are written as a unit.
"""

from __future__ import annotations

import sys
from importlib.metadata import PackageNotFoundError, version
from typing import Annotated

import typer

from camplan.commands import register_all
from camplan.commands._contract import CamplanGroup, State, exit_now

app = typer.Typer(cls=CamplanGroup, add_completion=False, no_args_is_help=True,
                  pretty_exceptions_enable=False,
                  help="camplan: where cameras go, how they are aimed, and how good that is.")


def _version() -> str:
    try:
        return version("camplan")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"camplan {_version()}")
        raise typer.Exit()


@app.callback()
def _options(
    debug: Annotated[bool, typer.Option("--debug", help="show the Python traceback of a "
                                                        "failure")] = False,
    show_version: Annotated[bool, typer.Option("--version", is_eager=True,
                                               callback=_print_version,
                                               help="print the version and exit")] = False,
) -> None:
    """camplan: where cameras go, how they are aimed, and how good that is."""
    State.debug = debug


register_all(app)


def main() -> None:  # pragma: no cover - console entry point
    code = typer.main.get_command(app).main(standalone_mode=False)
    if code == 130:  # a stage thread may still be running: do not wait for it
        exit_now(130)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
