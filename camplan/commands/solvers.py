"""`camplan solvers`: which solvers can run here, and why not."""

from __future__ import annotations

import typer
from rich.table import Table

from camplan.commands._common import (
    JsonOption,
    console,
    dumps,
)


def solvers(as_json: JsonOption = False) -> None:
    """Which solvers can run here, and why not."""
    from camplan.solvers import available, get_solver

    status = available()
    rows = []
    for name, (ok, why) in status.items():
        capabilities = get_solver(name).capabilities if "(" not in name else None
        rows.append({"solver": name, "available": ok, "why_not": why,
                     "exact": None if capabilities is None else capabilities.exact,
                     "bound": None if capabilities is None else capabilities.has_bound,
                     "senses": None if capabilities is None else sorted(capabilities.senses)})
    if as_json:
        typer.echo(dumps({"solvers": rows}))
        return
    table = Table(title="camplan solvers")
    for column in ("solver", "available", "exact", "bound", "senses", "why not"):
        table.add_column(column)
    for row in rows:
        table.add_row(row["solver"], "yes" if row["available"] else "no",
                      "yes" if row["exact"] else "no", "yes" if row["bound"] else "no",
                      ", ".join(row["senses"] or []), row["why_not"])
    console.print(table)


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(solvers)
