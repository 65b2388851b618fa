"""`camplan compare`: several solvers on one study, as an HTML report and its Markdown twin."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from camplan.commands._common import (
    JsonOption,
    SamplesOption,
    StudyArgument,
    build_matrix,
    check_solver,
    console,
    dumps,
    fail,
    load,
    make_problem,
)


def compare(
    study_path: StudyArgument,
    solvers: Annotated[str, typer.Option(help="comma-separated solver names")]
    = "bip,greedy,annealing",
    repeats: Annotated[int, typer.Option(help="runs per randomized solver (seeds 0..R-1)")] = 3,
    time_limit: Annotated[float, typer.Option(help="time limit per run, seconds")] = 30.0,
    cameras: Annotated[int | None, typer.Option(help="FIX_CAM: at most m cameras")] = None,
    k: Annotated[int | None, typer.Option(help="coverage multiplicity")] = None,
    samples: SamplesOption = 20_000,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/compare"),
    as_json: JsonOption = False,
) -> None:
    """Run several solvers on one study: an HTML report (and a Markdown twin) with the table of
    objective / bound / gap / seconds, convergence traces and every placement's map."""
    from camplan.evaluation.comparison import run_comparison
    from camplan.report.compare import write_reports

    names = [name.strip() for name in solvers.split(",") if name.strip()]
    if not names:
        fail("--solvers: give at least one solver name")
    for name in names:
        check_solver(name)
    if repeats < 1:
        fail(f"--repeats: must be at least 1, got {repeats}")
    study = load(study_path)
    vm = build_matrix(study)
    problem = make_problem(study, vm, cameras, None, k, False)
    comparison = run_comparison(study, problem, names, repeats, time_limit, samples,
                                progress=not as_json)
    paths = write_reports(comparison, out)
    if as_json:
        typer.echo(dumps({"study": study.name, "problem": repr(problem),
                           "rows": comparison.rows, "report": str(paths[0])}))
        return
    table = Table(title=f"{study.name}: {problem!r}")
    for column in ("solver", "objective", "bound", "gap", "seconds", "η", "status"):
        table.add_column(column)
    for row in comparison.rows:
        table.add_row(row["solver"], f"{row['objective']:.6g}" if row["objective"] is not None
                      else "—", f"{row['bound']:.6g}" if row["bound"] is not None else "—",
                      f"{row['gap']:.2%}" if row["gap"] is not None else "—",
                      f"{row['seconds']:.2f}", f"{row['eta']:.4f}" if row["eta"] is not None
                      else "—", row["status"])
    console.print(table)
    console.print(f"wrote {paths[0]} and {paths[1]}")


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(compare)
