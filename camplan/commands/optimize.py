"""`camplan optimize`: choose cameras for a study and write the result set."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from camplan.atomic import write_text
from camplan.commands._cluster import SchedulerOption, WorkersOption, open_cluster
from camplan.commands._common import (
    JsonOption,
    SamplesOption,
    SeedOption,
    StudyArgument,
    build_matrix,
    check_solver,
    dumps,
    estimate_eta,
    fail,
    key_value_table,
    load,
    make_problem,
    placement_map,
    run_solver,
    say,
)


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


def optimize(
    ctx: typer.Context,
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
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Choose cameras for a study; write placement.yaml, map.png, summary.json, summary.md."""
    from camplan.report.placement import write_placement

    check_solver(solver)
    if bound is not None and bound not in ("lp", "sdp"):
        fail(f"--bound: expected lp or sdp, got {bound!r}")
    client = open_cluster(ctx, workers, scheduler)
    study = load(study_path)
    vm = build_matrix(study, client=client)
    problem = make_problem(study, vm, cameras, coverage, k, drop_unreachable)
    result = run_solver(problem, solver, time_limit, seed, bound)
    summary = {"study": study.name, "solver": solver, "problem": repr(problem),
               "sense": problem.sense, "k": problem.k, "status": result.status,
               "cameras": int(result.chosen.size), "chosen": result.chosen.tolist(),
               "objective": result.objective, "bound": result.bound, "gap": result.gap,
               "seconds": result.seconds, "eta": None, "eta_ci": None, "samples": samples,
               "seed": seed}
    if not result.has_placement:
        if as_json:
            typer.echo(dumps(summary))
        fail(f"{study_path}: {solver} found no feasible placement ({result.status}"
              f"{': ' + result.message if result.message else ''})", code=1)
    estimate = estimate_eta(study, result, samples, seed, problem.k, client)
    summary.update(eta=estimate.eta, eta_ci=list(estimate.ci))
    out.mkdir(parents=True, exist_ok=True)
    write_placement(out / "placement.yaml", study, result.chosen, {
        "solver": solver, "status": result.status, "objective": result.objective,
        "bound": result.bound, "eta": round(estimate.eta, 6)})
    placement_map(study, study.candidates.subset(result.chosen), estimate, out / "map.png",
                   f"{study.name}: {result.chosen.size} cameras, {solver} — {estimate}")
    write_text(out / "summary.json", dumps(summary) + "\n")
    write_text(out / "summary.md", _summary_markdown(summary))
    if as_json:
        typer.echo(dumps(summary))
    say(as_json, _result_table(summary),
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


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(optimize)
