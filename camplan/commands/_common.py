"""What every command shares: argument types, the one-line failure, study loading, the
matrix build, figures and JSON output."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from camplan.atomic import atomic_path, check_output_file
from camplan.commands._contract import State, echo_line, progress_line, run_stage
from camplan.errors import InfeasibleError, InputError
from camplan.sizing import DEFAULT_MAX_MEMORY, DEFAULT_MAX_PAIRS

console = Console()


def finite_option(low: float | None = None, high: float | None = None,
                  low_open: bool = False):
    """A click callback refusing NaN, infinity and values outside [low, high]."""

    def check(value: float | None) -> float | None:
        if value is None:
            return value
        if not math.isfinite(value):
            raise typer.BadParameter(f"must be a finite number, got {value}")
        if low is not None and (value < low or (low_open and value == low)):
            raise typer.BadParameter(f"must be {'>' if low_open else '>='} {low:g}, got "
                                     f"{value:g}")
        if high is not None and value > high:
            raise typer.BadParameter(f"must be <= {high:g}, got {value:g}")
        return value

    return check


def parse_bytes(text: str | None) -> float | None:
    """Bytes from "4G", "500M", "1e9" (None stays None); BadParameter otherwise."""
    if text is None:
        return None
    units = {"": 1, "K": 1e3, "M": 1e6, "G": 1e9, "T": 1e12}
    number, unit = text.strip().upper().rstrip("B"), ""
    if number and number[-1] in units:
        number, unit = number[:-1], number[-1]
    try:
        value = float(number) * units[unit]
    except ValueError:
        raise typer.BadParameter(f"expected bytes such as 4G or 500M, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise typer.BadParameter(f"must be a positive size, got {text!r}")
    return value


StudyArgument = Annotated[Path, typer.Argument(metavar="STUDY", help="study file (YAML)",
                                               show_default=False)]
PlacementArgument = Annotated[Path, typer.Argument(metavar="PLACEMENT",
                                                   help="placement file (YAML)",
                                                   show_default=False)]
BackendOption = Annotated[str, typer.Option(metavar="NAME",
                                            help="occlusion backend: auto, embree or fcl")]
JsonOption = Annotated[bool, typer.Option("--json", help="print a JSON summary on stdout")]
SeedOption = Annotated[int, typer.Option(metavar="N", min=0,
                                         help="seed of every random choice (>= 0)")]
SamplesOption = Annotated[int, typer.Option(metavar="N", min=1,
                                            help="Monte-Carlo samples for η")]
CamerasOption = Annotated[int | None, typer.Option(metavar="M", min=1,
                                                   help="FIX_CAM: at most m cameras")]
KOption = Annotated[int | None, typer.Option(metavar="K", min=1,
                                             help="coverage multiplicity")]
TimeLimitOption = Annotated[float, typer.Option(
    metavar="S", callback=finite_option(0, low_open=True), help="solver time limit, seconds")]
MaxPairsOption = Annotated[float, typer.Option(
    metavar="N", callback=finite_option(1),
    help="refuse studies with more candidate × target pairs (also Monte-Carlo samples × "
         "cameras)")]


def _check_bytes(text: str | None) -> str | None:
    parse_bytes(text)
    return text


MaxMemoryOption = Annotated[str | None, typer.Option(
    metavar="BYTES", callback=_check_bytes,
    help=f"refuse studies whose matrix needs more memory, e.g. 8G "
         f"[default: {DEFAULT_MAX_MEMORY / 2**30:g} GiB]")]
OutFolderOption = Annotated[Path, typer.Option(metavar="DIR", help="output folder")]


def fail(message: str, code: int = 2) -> None:
    """Stop with one line (``camplan: message``) and exit status ``code``."""
    if code == 1:
        raise InfeasibleError(message)
    raise InputError(message)


def warn_all(lines: list[str] | tuple[str, ...]) -> None:
    """Print each warning as one line on stderr."""
    for line in lines:
        echo_line(f"warning: {line}")


def quiet(as_json: bool) -> None:
    """Under --json, no progress lines on stderr."""
    State.quiet = as_json


def say(as_json: bool, *renderables: Any) -> None:
    """Human output goes to stdout unless --json owns it (then to stderr)."""
    target = Console(stderr=True) if as_json else console
    for renderable in renderables:
        target.print(renderable)


def load(study_path: Path, max_pairs: float = DEFAULT_MAX_PAIRS,
         max_memory: str | None = None, in_memory: bool = True):
    """Load a study, refusing it (exit 2) when its estimated size is over the limits; a
    matrix kept out of core (``in_memory`` False: shards) has no memory limit unless
    ``max_memory`` is given."""
    from camplan.study import load_study

    memory = parse_bytes(max_memory) if max_memory is not None else (
        DEFAULT_MAX_MEMORY if in_memory else None)
    return run_stage(lambda: load_study(study_path, max_pairs=max_pairs, max_memory=memory),
                     stage="the loading of the study")


def build_matrix(study, backend: str = "auto", client=None, shard_dir: Path | None = None):
    """The study's visibility matrix (Ctrl-C stops it within a fraction of a second), on a
    Dask ``client`` when given; written as shards to ``shard_dir`` when given."""
    if study.size is not None:
        progress_line(f"building the visibility matrix: {study.size.describe()}")
    return run_stage(lambda: study.visibility(backend=backend, progress=False, client=client,
                                              shard_dir=shard_dir),
                     stage="the matrix build")


def saved_matrix(path: Path, study):
    """A matrix file (``.npz``) or shard folder (``camplan visibility --shards``), checked
    on load and against the study's candidates and targets."""
    import numpy as np

    from camplan.visibility import ShardedMatrix, VisibilityMatrix

    if path.is_dir():
        try:
            vm = ShardedMatrix(path)
        except (OSError, ValueError) as error:
            fail(f"--matrix: {path}: manifest.json: not a camplan shard folder ({error})")
        axes = run_stage(vm.axes)
    else:
        vm = axes = run_stage(lambda: VisibilityMatrix.load(path))
    expected = (len(study.targets), len(study.candidates))
    if vm.shape != expected:
        fail(f"--matrix: {path}: shape: {vm.shape[0]} × {vm.shape[1]}, but the study has "
             f"{expected[0]} target samples × {expected[1]} candidates")
    if not np.allclose(axes.candidates.position, study.candidates.position, atol=1e-6):
        fail(f"--matrix: {path}: candidate_position: the candidates differ from the study's")
    axes.candidates, axes.targets = study.candidates, study.targets  # the study's own tables
    return vm


def check_backend(name: str) -> None:
    from camplan.visibility.backends import available_backends

    usable = available_backends()
    if name != "auto" and name not in usable:
        fail(f"--backend: {name!r} is not available here (choose auto or "
             f"{', '.join(usable) or 'none'})")
    if not usable:
        fail("--backend: no occlusion backend is installed (embreex or python-fcl)")


def check_solver(name: str, option: str = "--solver") -> None:
    from camplan.solvers import get_solver, registered

    if name not in registered():
        fail(f"{option}: unknown solver {name!r} (choose from {', '.join(registered())})")
    # this solver's packages only: checking every solver would import cvxpy, SCIP, … each run
    ok, why = get_solver(name).is_available()
    if not ok:
        fail(f"{option}: {name}: {why}")


def check_suffix(path: Path | None, suffix: str, option: str) -> None:
    """Prove an output file option is usable before any work (suffix, folder writable)."""
    if path is not None:
        check_output_file(path, option, suffix)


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
        # "tight": the camera legend below the axes and the title are kept whole
        figure.savefig(temporary, dpi=120, bbox_inches="tight")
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
    """The problem of the study's requirement with the options' overrides."""
    if cameras is not None and coverage is not None:
        fail("--cameras: --cameras and --coverage exclude each other")
    sense = "fix" if cameras is not None else ("min" if coverage is not None else None)
    given = [name for name, value in (("--cameras", cameras), ("--coverage", coverage),
                                      ("--k", k)) if value is not None]
    try:
        problem = study.problem(vm, sense=sense, k=k, cameras=cameras, coverage=coverage)
    except ValueError as error:
        fail(f"{given[0] if given else f'{study.path}: requirement'}: {error}")
    if drop_unreachable and problem.sense == "min":
        problem = problem.drop_unreachable()
    return problem


def run_solver(problem, solver: str, time_limit: float | None, seed: int, bound: str | None,
               study_path: Path | None = None, progress=None):
    """Solve in a stage Ctrl-C can stop; a solver that supports it reports ``progress``
    (seconds, objective, bound) and keeps its incumbent when stopped."""
    from camplan.problems import UnreachableSamplesError
    from camplan.solvers import solve

    progress_line(f"solving with {solver} (time limit {time_limit:g} s; Ctrl-C keeps the "
                  f"incumbent)")
    try:
        return run_stage(lambda: solve(problem, solver, time_limit=time_limit, seed=seed,
                                       bound=bound, progress=progress), keeps_result=True,
                         stage="the solve")
    except UnreachableSamplesError as error:
        unseen = (f"{len(error.indices)} of {problem.n_targets} target samples cannot be seen "
                  f"by k = {problem.k} candidates")
        if problem.coverage is None:
            fail(f"{study_path or 'problem'}: targets: {unseen}, so no placement covers them "
                 f"all (proven); lower --k or pass --drop-unreachable to leave them out",
                 code=1)
        fail(f"{study_path or 'problem'}: coverage: {unseen}, so no placement covers "
             f"p = {problem.coverage:g} of the sample weight (proven); lower --coverage or --k, or "
             f"pass --drop-unreachable (p then counts the samples that can be seen)",
             code=1)
    except ValueError as error:  # a solver that does not handle this problem
        fail(f"--solver: {solver}: {error}")


def out_of_core_solvers() -> list[str]:
    """The registered solvers that read a matrix out of core (feature ``out_of_core``)."""
    from camplan.solvers.registry import get_solver, registered

    return [name for name in registered()
            if "out_of_core" in get_solver(name).capabilities.features]


def estimate_eta(study, placement, samples: int, seed: int, k: int | None, client=None):
    """Monte-Carlo η in a stage Ctrl-C can stop, on a Dask ``client`` when given."""
    from camplan.evaluation import monte_carlo

    map_cell = (study.spec.targets.sampling.spacing or 1.0) / 2
    progress_line(f"Monte-Carlo η from {samples:,} samples")
    return run_stage(lambda: monte_carlo(study, placement, samples=samples, seed=seed, k=k,
                                         map_cell=map_cell, progress=False, client=client),
                     stage="the Monte-Carlo estimate")


def placement_map(study, cameras, estimate, path: Path, title: str) -> None:
    from camplan.report import plot_placement

    figure, ax = new_figure(study.environment)
    plot_placement(study.environment, cameras, study.targets, estimate.map, ax=ax, title=title,
                   legend=True)
    save_figure(figure, path)


