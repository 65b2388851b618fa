"""What every command shares: argument types, the one-line failure, study loading, the
matrix build, figures and JSON output."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from camplan.atomic import atomic_path
from camplan.errors import StudyError

console = Console()

StudyArgument = Annotated[Path, typer.Argument(help="study file (YAML)")]
PlacementArgument = Annotated[Path, typer.Argument(help="placement file (YAML)")]
BackendOption = Annotated[str, typer.Option(help="occlusion backend: auto, embree or fcl")]
JsonOption = Annotated[bool, typer.Option("--json", help="print a JSON summary on stdout")]
SeedOption = Annotated[int, typer.Option(help="seed of every random choice")]
SamplesOption = Annotated[int, typer.Option(help="Monte-Carlo samples for η")]


def fail(message: str, code: int = 2) -> None:
    typer.echo(f"camplan: {message}", err=True)
    raise typer.Exit(code)


def say(as_json: bool, *renderables: Any) -> None:
    """Human output goes to stdout unless --json owns it (then to stderr)."""
    target = Console(stderr=True) if as_json else console
    for renderable in renderables:
        target.print(renderable)


def load(study_path: Path):
    from camplan.study import load_study

    try:
        return load_study(study_path)
    except StudyError as error:
        fail(str(error))


def build_matrix(study, backend: str = "auto", client=None):
    try:
        return study.visibility(backend=backend, client=client)
    except (ValueError, RuntimeError) as error:
        fail(f"--backend: {error}")


def check_solver(name: str) -> None:
    from camplan.solvers import available

    status = available()
    if name not in status:
        names = ", ".join(n for n in status if "(" not in n)
        fail(f"--solver: unknown solver {name!r} (choose from {names})")
    ok, why = status[name]
    if not ok:
        fail(f"--solver: {why}")


def check_suffix(path: Path | None, suffix: str, option: str) -> None:
    if path is not None and path.suffix.lower() != suffix:
        fail(f"{option}: {path}: expected a {suffix} file")


def new_figure(environment, width: float = 9.0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xmin, ymin, xmax, ymax = environment.bounds
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    return plt.subplots(figsize=(width, min(max(0.78 * width * aspect, 3.5), 10) + 1))


def save_figure(figure, path: Path) -> None:
    import matplotlib.pyplot as plt

    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=120)
    plt.close(figure)


def json_default(value: Any) -> Any:
    if isinstance(value, np.integer | np.floating):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(type(value).__name__)


def dumps(data: dict) -> str:
    return json.dumps(data, indent=2, default=json_default)


def key_value_table(title: str, rows: list[tuple[str, str]]) -> Table:
    table = Table(title=title, show_header=False)
    for name, value in rows:
        table.add_row(name, value)
    return table



def make_problem(study, vm, cameras: int | None, coverage: float | None, k: int | None,
             drop_unreachable: bool):
    from camplan.problems import Problem

    if cameras is not None and coverage is not None:
        fail("--cameras and --coverage exclude each other")
    sense = "fix" if cameras is not None else ("min" if coverage is not None else None)
    try:
        problem = Problem.from_visibility(vm, study.requirement, sense=sense, k=k,
                                          cameras=cameras, coverage=coverage)
    except ValueError as error:
        fail(f"{study.path}: requirement: {error}")
    if drop_unreachable and problem.sense == "min":
        problem = problem.drop_unreachable()
    return problem


def run_solver(problem, solver: str, time_limit: float | None, seed: int, bound: str | None):
    from camplan.problems import UnreachableSamplesError
    from camplan.solvers import solve

    try:
        return solve(problem, solver, time_limit=time_limit, seed=seed, bound=bound)
    except UnreachableSamplesError as error:
        fail(f"{error} (or pass --drop-unreachable)", code=1)
    except ValueError as error:  # a solver that does not handle this problem
        fail(f"--solver: {error}")


def estimate_eta(study, placement, samples: int, seed: int, k: int | None, client=None):
    from camplan.evaluation import monte_carlo

    map_cell = (study.spec.targets.sampling.spacing or 1.0) / 2
    return monte_carlo(study, placement, samples=samples, seed=seed, k=k, map_cell=map_cell,
                       client=client)


def placement_map(study, cameras, estimate, path: Path, title: str) -> None:
    from camplan.report import plot_placement

    figure, ax = new_figure(study.environment)
    plot_placement(study.environment, cameras, study.targets, estimate.map, ax=ax, title=title)
    save_figure(figure, path)


