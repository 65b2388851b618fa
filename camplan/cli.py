"""The ``camplan`` command line.

Exit status: 0 done, 1 the solver found no feasible answer, 2 bad input (one line
``camplan: FILE: FIELD: PROBLEM`` on stderr, nothing written). ``--json`` prints a machine-
readable summary on stdout. Outputs are written atomically.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from camplan.atomic import atomic_path, write_text
from camplan.errors import StudyError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="camplan: where cameras go, how they are aimed, and how good that is.")
console = Console()

StudyArgument = Annotated[Path, typer.Argument(help="study file (YAML)")]
PlacementArgument = Annotated[Path, typer.Argument(help="placement file (YAML)")]
BackendOption = Annotated[str, typer.Option(help="occlusion backend: auto, embree or fcl")]
JsonOption = Annotated[bool, typer.Option("--json", help="print a JSON summary on stdout")]
SeedOption = Annotated[int, typer.Option(help="seed of every random choice")]
SamplesOption = Annotated[int, typer.Option(help="Monte-Carlo samples for η")]


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"camplan: {message}", err=True)
    raise typer.Exit(code)


def _say(as_json: bool, *renderables: Any) -> None:
    """Human output goes to stdout unless --json owns it (then to stderr)."""
    target = Console(stderr=True) if as_json else console
    for renderable in renderables:
        target.print(renderable)


def _load(study_path: Path):
    from camplan.study import load_study

    try:
        return load_study(study_path)
    except StudyError as error:
        _fail(str(error))


def _build(study, backend: str = "auto"):
    try:
        return study.visibility(backend=backend)
    except (ValueError, RuntimeError) as error:
        _fail(f"--backend: {error}")


def _check_solver(name: str) -> None:
    from camplan.solvers import available

    status = available()
    if name not in status:
        names = ", ".join(n for n in status if "(" not in n)
        _fail(f"--solver: unknown solver {name!r} (choose from {names})")
    ok, why = status[name]
    if not ok:
        _fail(f"--solver: {why}")


def _check_suffix(path: Path | None, suffix: str, option: str) -> None:
    if path is not None and path.suffix.lower() != suffix:
        _fail(f"{option}: {path}: expected a {suffix} file")


def _figure(environment, width: float = 9.0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xmin, ymin, xmax, ymax = environment.bounds
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    return plt.subplots(figsize=(width, min(max(0.78 * width * aspect, 3.5), 10) + 1))


def _save(figure, path: Path) -> None:
    import matplotlib.pyplot as plt

    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=120)
    plt.close(figure)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.integer | np.floating):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(type(value).__name__)


def _dumps(data: dict) -> str:
    return json.dumps(data, indent=2, default=_json_default)


# ---------------------------------------------------------------------------------- visibility
def _coverage_plot(vm, study, path: Path) -> None:
    from camplan.report import plot_coverage_map

    figure, ax = _figure(study.environment)
    plot_coverage_map(vm, study.environment, ax=ax,
                      title=f"{study.name}: candidates seeing each position")
    _save(figure, path)


def _key_value_table(title: str, rows: list[tuple[str, str]]) -> Table:
    table = Table(title=title, show_header=False)
    for name, value in rows:
        table.add_row(name, value)
    return table


def _visibility_table(summary: dict, title: str) -> Table:
    rows = [
        ("matrix (targets × candidates)", f"{summary['targets']:,} × {summary['candidates']:,}"),
        ("target positions / candidate locations",
         f"{summary['target_positions']:,} / {summary['locations']:,}"),
        ("nonzeros (density)", f"{summary['nonzeros']:,} ({summary['density']:.2%})"),
        ("pairs", f"{summary['pairs']:,}"),
        ("pruned before ray casting", f"{summary['pruned_before_casting']:,}"),
        ("segments cast", f"{summary['segments_cast']:,}"),
        ("backend / seconds", f"{summary['backend']} / {summary['seconds']:.3f}"),
        ("samples no candidate sees", f"{summary['unseen_targets']:,}"),
    ]
    return _key_value_table(title, rows)


@app.command()
def visibility(
    study_path: StudyArgument,
    backend: BackendOption = "auto",
    save: Annotated[Path | None, typer.Option("--save", help="write the matrix (.npz)")] = None,
    as_json: JsonOption = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="write a coverage map (.png)")]
    = None,
) -> None:
    """Build the visibility matrix of a study and report its size and cost."""
    _check_suffix(save, ".npz", "--save")
    _check_suffix(plot, ".png", "--plot")
    study = _load(study_path)
    vm = _build(study, backend)
    summary = {"study": study.name, **vm.summary()}
    if save is not None:
        vm.save(save)
    if plot is not None:
        _coverage_plot(vm, study, plot)
    if as_json:
        typer.echo(_dumps(summary))
    else:
        console.print(_visibility_table(summary, f"visibility of {study.name}"))


# ---------------------------------------------------------------------------------- optimize
def _problem(study, vm, cameras: int | None, coverage: float | None, k: int | None,
             drop_unreachable: bool):
    from camplan.problems import Problem

    if cameras is not None and coverage is not None:
        _fail("--cameras and --coverage exclude each other")
    sense = "fix" if cameras is not None else ("min" if coverage is not None else None)
    try:
        problem = Problem.from_visibility(vm, study.requirement, sense=sense, k=k,
                                          cameras=cameras, coverage=coverage)
    except ValueError as error:
        _fail(f"{study.path}: requirement: {error}")
    if drop_unreachable and problem.sense == "min":
        problem = problem.drop_unreachable()
    return problem


def _solve(problem, solver: str, time_limit: float | None, seed: int, bound: str | None):
    from camplan.problems import UnreachableSamplesError
    from camplan.solvers import solve

    try:
        return solve(problem, solver, time_limit=time_limit, seed=seed, bound=bound)
    except UnreachableSamplesError as error:
        _fail(f"{error} (or pass --drop-unreachable)", code=1)
    except ValueError as error:  # a solver that does not handle this problem
        _fail(f"--solver: {error}")


def _eta(study, placement, samples: int, seed: int, k: int | None):
    from camplan.evaluation import monte_carlo

    map_cell = (study.spec.targets.sampling.spacing or 1.0) / 2
    return monte_carlo(study, placement, samples=samples, seed=seed, k=k, map_cell=map_cell)


def _placement_map(study, cameras, estimate, path: Path, title: str) -> None:
    from camplan.report import plot_placement

    figure, ax = _figure(study.environment)
    plot_placement(study.environment, cameras, study.targets, estimate.map, ax=ax, title=title)
    _save(figure, path)


def _result_table(summary: dict) -> Table:
    bound = summary["bound"]
    rows = [("problem", summary["problem"]), ("status", summary["status"]),
            ("cameras", str(summary["cameras"])),
            ("objective", f"{summary['objective']:.6g}" if summary["objective"] is not None
             else "—"),
            ("bound / gap", f"{bound:.6g} / {summary['gap']:.2%}" if bound is not None
             and summary["gap"] is not None else "—"),
            ("seconds", f"{summary['seconds']:.2f}")]
    if summary.get("eta") is not None:
        low, high = summary["eta_ci"]
        rows.append(("η (Monte Carlo)", f"{summary['eta']:.4f} (95 % CI {low:.4f}–{high:.4f})"))
    return _key_value_table(f"{summary['study']}: {summary['solver']}", rows)


@app.command()
def optimize(
    study_path: StudyArgument,
    solver: Annotated[str, typer.Option(help="solver name (see `camplan solvers`)")] = "bip",
    cameras: Annotated[int | None, typer.Option(help="FIX_CAM: at most m cameras")] = None,
    coverage: Annotated[float | None, typer.Option(help="MIN_CAM: cover a fraction p")] = None,
    k: Annotated[int | None, typer.Option(help="coverage multiplicity")] = None,
    time_limit: Annotated[float, typer.Option(help="solver time limit, seconds")] = 30.0,
    seed: SeedOption = 0,
    bound: Annotated[str | None, typer.Option(help="also compute a bound: lp or sdp")] = None,
    samples: SamplesOption = 50_000,
    drop_unreachable: Annotated[bool, typer.Option(
        help="MIN_CAM: drop samples no candidate set can see k times")] = False,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/optimize"),
    as_json: JsonOption = False,
) -> None:
    """Choose cameras for a study; write placement.yaml, map.png, summary.json, summary.md."""
    from camplan.report.placement import write_placement

    _check_solver(solver)
    if bound is not None and bound not in ("lp", "sdp"):
        _fail(f"--bound: expected lp or sdp, got {bound!r}")
    study = _load(study_path)
    vm = _build(study)
    problem = _problem(study, vm, cameras, coverage, k, drop_unreachable)
    result = _solve(problem, solver, time_limit, seed, bound)
    summary = {"study": study.name, "solver": solver, "problem": repr(problem),
               "sense": problem.sense, "k": problem.k, "status": result.status,
               "cameras": int(result.chosen.size), "chosen": result.chosen.tolist(),
               "objective": result.objective, "bound": result.bound, "gap": result.gap,
               "seconds": result.seconds, "eta": None, "eta_ci": None, "samples": samples,
               "seed": seed}
    if not result.has_placement:
        if as_json:
            typer.echo(_dumps(summary))
        _fail(f"{study_path}: {solver} found no feasible placement ({result.status}"
              f"{': ' + result.message if result.message else ''})", code=1)
    estimate = _eta(study, result, samples, seed, problem.k)
    summary.update(eta=estimate.eta, eta_ci=list(estimate.ci))
    out.mkdir(parents=True, exist_ok=True)
    write_placement(out / "placement.yaml", study, result.chosen, {
        "solver": solver, "status": result.status, "objective": result.objective,
        "bound": result.bound, "eta": round(estimate.eta, 6)})
    _placement_map(study, study.candidates.subset(result.chosen), estimate, out / "map.png",
                   f"{study.name}: {result.chosen.size} cameras, {solver} — {estimate}")
    write_text(out / "summary.json", _dumps(summary) + "\n")
    write_text(out / "summary.md", _summary_markdown(summary))
    if as_json:
        typer.echo(_dumps(summary))
    _say(as_json, _result_table(summary),
         f"wrote {out}/placement.yaml, map.png, summary.json, summary.md")


def _summary_markdown(summary: dict) -> str:
    lines = [f"# {summary['study']} — {summary['solver']}", "", "| quantity | value |", "|---|---|"]
    shown = dict(summary)
    if summary["gap"] is not None:
        shown["gap"] = f"{summary['gap']:.2%}"
    if summary["eta_ci"] is not None:
        shown["eta_ci"] = "{:.4f}–{:.4f}".format(*summary["eta_ci"])
    for key in ("problem", "status", "cameras", "objective", "bound", "gap", "seconds", "eta",
                "eta_ci", "samples", "seed"):
        value = shown[key]
        lines.append(f"| {key} | {f'{value:.6g}' if isinstance(value, float) else value} |")
    return "\n".join(lines) + "\n\n![placement map](map.png)\n"


# ---------------------------------------------------------------------------------- evaluate
@app.command()
def evaluate(
    study_path: StudyArgument,
    placement_path: PlacementArgument,
    samples: SamplesOption = 100_000,
    seed: SeedOption = 0,
    k: Annotated[int | None, typer.Option(help="coverage multiplicity")] = None,
    out: Annotated[Path | None, typer.Option(help="folder for map.png and evaluation.json")]
    = None,
    as_json: JsonOption = False,
) -> None:
    """Monte-Carlo η of a placement file, each camera's contribution, and a map."""
    from camplan.report.placement import read_placement

    study = _load(study_path)
    try:
        placement = read_placement(placement_path, study)
    except StudyError as error:
        _fail(str(error))
    if samples <= 0:
        _fail(f"--samples: must be positive, got {samples}")
    estimate = _eta(study, placement.cameras, samples, seed, k)
    cameras = placement.cameras
    rows = [{"camera": i + 1, "candidate": int(placement.candidate[i]),
             "type": cameras.camera_types[cameras.type[i]].name,
             "position": [round(float(v), 3) for v in cameras.position[i]],
             "yaw_deg": round(float(np.degrees(cameras.yaw[i])), 2),
             "sees": float(estimate.per_camera[i])} for i in range(len(cameras))]
    summary = {"study": study.name, "placement": str(placement_path), "eta": estimate.eta,
               "eta_ci": list(estimate.ci), "k": estimate.k, "samples": samples, "seed": seed,
               "cameras": rows}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _placement_map(study, cameras, estimate, out / "map.png",
                       f"{study.name}: {placement_path.name} — {estimate}")
        write_text(out / "evaluation.json", _dumps(summary) + "\n")
    if as_json:
        typer.echo(_dumps(summary))
        return
    table = Table(title=f"{study.name}: {placement_path.name} — {estimate}")
    for column in ("camera", "candidate", "type", "position (m)", "yaw (°)", "sees"):
        table.add_column(column)
    for row in rows:
        table.add_row(str(row["camera"]), str(row["candidate"]) if row["candidate"] >= 0
                      else "—", row["type"], str(row["position"]), f"{row['yaw_deg']:.1f}",
                      f"{row['sees']:.1%}")
    console.print(table)


# ---------------------------------------------------------------------------------- compare
@app.command()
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
    from camplan.report.compare import run_comparison, write_reports

    names = [name.strip() for name in solvers.split(",") if name.strip()]
    if not names:
        _fail("--solvers: give at least one solver name")
    for name in names:
        _check_solver(name)
    if repeats < 1:
        _fail(f"--repeats: must be at least 1, got {repeats}")
    study = _load(study_path)
    vm = _build(study)
    problem = _problem(study, vm, cameras, None, k, False)
    comparison = run_comparison(study, problem, names, repeats, time_limit, samples,
                                progress=not as_json)
    paths = write_reports(comparison, out)
    if as_json:
        typer.echo(_dumps({"study": study.name, "problem": repr(problem),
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


# ---------------------------------------------------------------------------------- render
@app.command()
def render(
    study_path: StudyArgument,
    placement_path: PlacementArgument,
    out: Annotated[Path, typer.Option(help="glTF file to write (.glb)")] = Path("scene.glb"),
    frustum_depth: Annotated[float | None, typer.Option(help="frustum length, metres")] = None,
) -> None:
    """The environment and the placed cameras with their view frusta as a glTF scene."""
    from camplan.report.placement import read_placement
    from camplan.report.render import export_glb

    _check_suffix(out, ".glb", "--out")
    study = _load(study_path)
    try:
        placement = read_placement(placement_path, study)
    except StudyError as error:
        _fail(str(error))
    export_glb(out, study.environment, placement.cameras, frustum_depth)
    console.print(f"wrote {out} ({len(placement.cameras)} cameras)")


# ---------------------------------------------------------------------------------- solvers
@app.command()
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
        typer.echo(_dumps({"solvers": rows}))
        return
    table = Table(title="camplan solvers")
    for column in ("solver", "available", "exact", "bound", "senses", "why not"):
        table.add_column(column)
    for row in rows:
        table.add_row(row["solver"], "yes" if row["available"] else "no",
                      "yes" if row["exact"] else "no", "yes" if row["bound"] else "no",
                      ", ".join(row["senses"] or []), row["why_not"])
    console.print(table)


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
