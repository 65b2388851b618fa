"""`camplan optimize`: choose cameras for a study and write the result set."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from camplan.atomic import check_output_folder, output_lock, result_folder, write_text
from camplan.commands._cluster import (
    SchedulerOption,
    WorkersOption,
    check_cluster_options,
    open_cluster,
)
from camplan.commands._common import (
    CamerasOption,
    JsonOption,
    KOption,
    MaxMemoryOption,
    MaxPairsOption,
    OutFolderOption,
    SamplesOption,
    SeedOption,
    StudyArgument,
    TimeLimitOption,
    build_matrix,
    check_solver,
    dumps,
    estimate_eta,
    fail,
    finite_option,
    key_value_table,
    load,
    make_problem,
    out_of_core_solvers,
    placement_map,
    quiet,
    run_solver,
    saved_matrix,
    say,
    warn_all,
)
from camplan.commands._contract import progress_line
from camplan.errors import NoAnswerError
from camplan.sizing import DEFAULT_MAX_PAIRS

#: The files of a result folder (what a later run may replace).
RESULT_FILES = frozenset({"placement.yaml", "map.png", "summary.json", "summary.md"})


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
    return key_value_table(f"{summary['study']}: {summary['solver']}", rows)


def _stopped(result) -> None:
    """Ctrl-C during the solve: say what the solver had, write nothing, exit 130."""
    from camplan.commands._contract import echo_line

    if result is not None and result.has_placement:
        gap = f"{result.gap:.2%}" if result.gap is not None else "—"
        echo_line(f"interrupted (Ctrl-C) during the solve; the solver's incumbent: "
                  f"{result.chosen.size} cameras, objective {result.objective:.6g}, bound "
                  f"{result.bound if result.bound is not None else '—'}, gap {gap} "
                  f"(status {result.status}); nothing written")
    else:
        echo_line("interrupted (Ctrl-C) during the solve, before any incumbent; nothing "
                  "written")
    raise typer.Exit(130)


def _progress_printer(as_json: bool):
    """A ``progress(seconds, objective, bound)`` callback printing one stderr line at most
    every second; None under --json (quiet)."""
    if as_json:
        return None
    last = [-1.0]

    def show(seconds: float, objective: float | None, bound: float | None) -> None:
        if seconds - last[0] >= 1.0:
            last[0] = seconds
            shown = ["—" if v is None else f"{v:.6g}" for v in (objective, bound)]
            typer.echo(f"  {seconds:7.1f} s  incumbent {shown[0]}  bound {shown[1]}",
                       err=True)

    return show


def optimize(
    ctx: typer.Context,
    study_path: StudyArgument,
    solver: Annotated[str, typer.Option(metavar="NAME",
                                        help="solver name (see `camplan solvers`)")] = "auto",
    cameras: CamerasOption = None,
    coverage: Annotated[float | None, typer.Option(
        metavar="P", callback=finite_option(0, 1, low_open=True),
        help="MIN_CAM: cover a fraction p (0 < p <= 1)")] = None,
    k: KOption = None,
    time_limit: TimeLimitOption = 30.0,
    seed: SeedOption = 0,
    bound: Annotated[str | None, typer.Option(metavar="lp|sdp",
                                              help="also compute a bound: lp or sdp")] = None,
    samples: SamplesOption = 50_000,
    drop_unreachable: Annotated[bool, typer.Option(
        help="MIN_CAM: drop samples no candidate set can see k times")] = False,
    out: OutFolderOption = Path("results/optimize"),
    matrix: Annotated[Path | None, typer.Option(
        metavar="M.npz|DIR", help="use this saved matrix (camplan visibility --save) or "
                                  "shard folder (--shards: solved out of core) instead of "
                                  "building it; it must belong to the study")] = None,
    max_pairs: MaxPairsOption = DEFAULT_MAX_PAIRS,
    max_memory: MaxMemoryOption = None,
    as_json: JsonOption = False,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Choose cameras for a study; write placement.yaml, map.png, summary.json, summary.md."""
    quiet(as_json)
    check_cluster_options(workers, scheduler)
    from camplan import interrupt
    from camplan.report.placement import write_placement
    from camplan.report.summary import add_eta, optimize_summary, summary_markdown
    from camplan.sizing import check_monte_carlo
    from camplan.suspicious import problem_warnings, study_warnings

    check_solver(solver)
    sharded = matrix is not None and matrix.is_dir()
    if sharded and solver not in out_of_core_solvers():
        fail(f"--solver: {solver}: cannot solve from a shard folder (the matrix stays out of "
             f"core); use {', '.join(out_of_core_solvers())}")
    if bound is not None and bound not in ("lp", "sdp"):
        fail(f"--bound: expected lp or sdp, got {bound!r}")
    if cameras is not None and coverage is not None:
        fail("--cameras: --cameras and --coverage exclude each other")
    check_output_folder(out, replaceable=RESULT_FILES)
    with output_lock(out):
        study = load(study_path, max_pairs, max_memory, in_memory=not sharded)
        m = cameras or (None if coverage is not None else study.requirement.cameras)
        check_monte_carlo(samples, m or len(study.candidates), max_pairs)
        warnings = study_warnings(study)
        warn_all(warnings)
        client = open_cluster(ctx, workers, scheduler)
        vm = (build_matrix(study, client=client) if matrix is None
              else saved_matrix(matrix, study))
        problem = make_problem(study, vm, cameras, coverage, k, drop_unreachable)
        late = problem_warnings(problem, problem.cameras if problem.sense == "fix" else None)
        warn_all(late)
        warnings += late
        result = run_solver(problem, solver, time_limit, seed, bound, study_path,
                            _progress_printer(as_json))
        if interrupt.requested():
            _stopped(result)
        if result is not None and "out_of_core" in result.info:  # auto says what it ran
            progress_line(result.info["out_of_core"])
        if bound is not None and result is not None and f"{bound}_bound" in result.info \
                and result.info[f"{bound}_bound"] is None:  # asked for, not delivered
            why = result.info.get("bound_message", "no bound").removeprefix(f"{bound}: ")
            late = [f"--bound: {bound}: {why}; the bound shown is "
                    f"{result.info.get('bound_method') or solver}'s"]
            warn_all(late)
            warnings += late
        summary = optimize_summary(study, solver, problem, result, samples, seed, warnings)
        if not result.has_placement:
            if as_json:
                typer.echo(dumps(summary))
            why = f"{result.status}{': ' + result.message if result.message else ''}"
            if result.status == "infeasible":
                fail(f"{study_path}: requirement: {solver} proved that no placement meets it "
                     f"({why})", code=1)
            raise NoAnswerError(f"{study_path}: {solver} found no placement ({why}); try a "
                                f"longer --time-limit or another --solver")
        estimate = estimate_eta(study, result, samples, seed, problem.k, client)
        summary = add_eta(summary, estimate)
        with result_folder(out) as staging:
            write_placement(staging / "placement.yaml", study, result.chosen, {
                "solver": solver, "status": result.status, "objective": result.objective,
                "bound": result.bound, "eta": round(estimate.eta, 6)})
            placement_map(study, study.candidates.subset(result.chosen), estimate,
                          staging / "map.png",
                          f"{study.name}: {result.chosen.size} cameras, {solver} — {estimate}")
            write_text(staging / "summary.json", dumps(summary) + "\n")
            write_text(staging / "summary.md", summary_markdown(summary))
    if as_json:
        typer.echo(dumps(summary))
    say(as_json, _result_table(summary),
        f"wrote {out}/placement.yaml, map.png, summary.json, summary.md")


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(optimize)
