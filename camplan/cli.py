"""The ``camplan`` command line: the Typer app and its entry point.

Each command lives in its own module of `camplan.commands` and registers itself here.
Exit status: 0 done, 1 the solver found no feasible answer, 2 bad input (one line
``camplan: FILE: FIELD: PROBLEM`` on stderr, nothing written). ``--json`` prints a machine-
readable summary on stdout. Outputs are written atomically.
"""

from __future__ import annotations

import sys

import typer

from camplan.commands import register_all

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="camplan: where cameras go, how they are aimed, and how good that is.")
register_all(app)


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
