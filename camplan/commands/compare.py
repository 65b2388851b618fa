"""`camplan compare`: several solvers on one study, as an HTML report and its Markdown twin."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from camplan.atomic import check_output_folder, output_lock, result_folder
from camplan.commands._common import (
    CamerasOption,
    JsonOption,
    KOption,
    MaxMemoryOption,
    MaxPairsOption,
    OutFolderOption,
    SamplesOption,
    StudyArgument,
    TimeLimitOption,
    build_matrix,
    check_solver,
    console,
    dumps,
    fail,
    load,
    make_problem,
    quiet,
    warn_all,
)
from camplan.sizing import DEFAULT_MAX_PAIRS

#: The files of a result folder (what a later run may replace).
RESULT_FILES = frozenset({"report.html", "report.md", "convergence.png", "bars.png",
                                "placements.png"})


def compare(
    study_path: StudyArgument,
    solvers: Annotated[str, typer.Option(metavar="A,B,…", help="comma-separated solver names")]
    = "bip,greedy,annealing",
    repeats: Annotated[int, typer.Option(metavar="R", min=1,
                                         help="runs per randomized solver (seeds 0..R-1)")] = 3,
    time_limit: TimeLimitOption = 30.0,
    cameras: CamerasOption = None,
    k: KOption = None,
    samples: SamplesOption = 20_000,
    out: OutFolderOption = Path("results/compare"),
    max_pairs: MaxPairsOption = DEFAULT_MAX_PAIRS,
    max_memory: MaxMemoryOption = None,
    as_json: JsonOption = False,
) -> None:
    """Run several solvers on one study: an HTML report (and a Markdown twin) with the table of
    objective / bound / gap / seconds, convergence traces and every placement's map."""
    quiet(as_json)
    from camplan.commands._contract import run_stage
    from camplan.evaluation.comparison import run_comparison
    from camplan.report.compare import write_reports
    from camplan.sizing import check_monte_carlo
    from camplan.suspicious import problem_warnings, study_warnings

    names = [name.strip() for name in solvers.split(",") if name.strip()]
    if not names:
        fail("--solvers: give at least one solver name")
    for name in names:
        check_solver(name, "--solvers")
    check_output_folder(out, replaceable=RESULT_FILES)
    with output_lock(out):
        study = load(study_path, max_pairs, max_memory)
        check_monte_carlo(samples * len(names) * repeats,
                          cameras or study.requirement.cameras or len(study.candidates),
                          max_pairs)
        warnings = study_warnings(study)
        warn_all(warnings)
        vm = build_matrix(study)
        problem = make_problem(study, vm, cameras, None, k, False)
        late = problem_warnings(problem, problem.cameras if problem.sense == "fix" else None)
        warn_all(late)
        comparison = run_stage(lambda: run_comparison(study, problem, names, repeats,
                                                      time_limit, samples,
                                                      progress=not as_json))
        with result_folder(out) as staging:
            write_reports(comparison, staging)
        paths = [out / "report.html", out / "report.md"]
    if as_json:
        typer.echo(dumps({"study": study.name, "problem": repr(problem),
                           "rows": comparison.rows, "report": str(paths[0]),
                          "warnings": warnings + late}))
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
