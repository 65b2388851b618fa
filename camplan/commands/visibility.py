"""`camplan visibility`: build a study's matrix and report its size and cost."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from camplan.commands._cluster import (
    SchedulerOption,
    WorkersOption,
    check_cluster_options,
    open_cluster,
)
from camplan.commands._common import (
    BackendOption,
    JsonOption,
    MaxMemoryOption,
    MaxPairsOption,
    StudyArgument,
    build_matrix,
    check_backend,
    check_suffix,
    console,
    dumps,
    fail,
    key_value_table,
    load,
    new_figure,
    quiet,
    save_figure,
    warn_all,
)
from camplan.sizing import DEFAULT_MAX_PAIRS


def _coverage_plot(vm, study, path: Path) -> None:
    from camplan.report import plot_coverage_map

    figure, ax = new_figure(study.environment)
    plot_coverage_map(vm, study.environment, ax=ax,
                      title=f"{study.name}: candidates seeing each position")
    save_figure(figure, path)




def _summary(vm, study, plot: Path | None, warnings: list[str]) -> dict:
    """The command's summary of ``vm`` (in memory or sharded), and its plot if asked for."""
    summary = {"study": study.name, **vm.summary(), "warnings": warnings}
    if plot is not None:  # before anything is saved: it is the part that can still fail
        _coverage_plot(vm, study, plot)
    return summary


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
    return key_value_table(title, rows)


def visibility(
    ctx: typer.Context,
    study_path: StudyArgument,
    backend: BackendOption = "auto",
    save: Annotated[Path | None, typer.Option("--save", metavar="M.npz",
                                              help="write the matrix (.npz)")] = None,
    as_json: JsonOption = False,
    plot: Annotated[Path | None, typer.Option("--plot", metavar="MAP.png",
                                              help="write a coverage map (.png)")] = None,
    max_pairs: MaxPairsOption = DEFAULT_MAX_PAIRS,
    max_memory: MaxMemoryOption = None,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    shards: Annotated[Path | None, typer.Option(
        "--shards", metavar="DIR",
        help="write the matrix out of core, one .npz per tile, to the folder DIR (for "
             "`camplan optimize --matrix DIR`); no memory limit unless --max-memory")] = None,
) -> None:
    """Build the visibility matrix of a study and report its size and cost."""
    quiet(as_json)
    check_cluster_options(workers, scheduler)
    from camplan.atomic import check_output_folder, output_lock, result_folder
    from camplan.suspicious import study_warnings
    from camplan.visibility.shards import shard_files

    check_suffix(save, ".npz", "--save")
    check_suffix(plot, ".png", "--plot")
    check_backend(backend)
    if shards is not None:
        if save is not None:
            fail("--shards: --save and --shards exclude each other (shards are saved as built)")
        check_output_folder(shards, "--shards", replaceable=shard_files(shards))
    study = load(study_path, max_pairs, max_memory, in_memory=shards is None)
    warnings = study_warnings(study)
    warn_all(warnings)
    client = open_cluster(ctx, workers, scheduler)
    if shards is None:
        vm = build_matrix(study, backend, client)
        summary = _summary(vm, study, plot, warnings)
    else:  # written as a unit: a staging folder beside DIR replaces it when all is done
        with output_lock(shards), result_folder(shards) as staging:
            vm = build_matrix(study, backend, client, shard_dir=staging)
            summary = {**_summary(vm, study, plot, warnings), "shards": str(shards)}
    if save is not None:
        vm.save(save)
    if as_json:
        typer.echo(dumps(summary))
    else:
        console.print(_visibility_table(summary, f"visibility of {study.name}"))
        if shards is not None:
            console.print(f"wrote {shards}/ ({len(shard_files(shards)) - 2} shards)")


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(visibility)
