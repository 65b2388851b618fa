"""`camplan evaluate`: the Monte-Carlo η of a placement file."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from typing import Annotated

import numpy as np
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
    JsonOption,
    KOption,
    MaxMemoryOption,
    MaxPairsOption,
    PlacementArgument,
    SamplesOption,
    SeedOption,
    StudyArgument,
    console,
    dumps,
    estimate_eta,
    load,
    placement_map,
    quiet,
    warn_all,
)
from camplan.sizing import DEFAULT_MAX_PAIRS

#: The files of a result folder (what a later run may replace).
RESULT_FILES = frozenset({"map.png", "evaluation.json"})


def evaluate(
    ctx: typer.Context,
    study_path: StudyArgument,
    placement_path: PlacementArgument,
    samples: SamplesOption = 100_000,
    seed: SeedOption = 0,
    k: KOption = None,
    out: Annotated[Path | None, typer.Option(metavar="DIR",
                                             help="folder for map.png and evaluation.json")]
    = None,
    max_pairs: MaxPairsOption = DEFAULT_MAX_PAIRS,
    max_memory: MaxMemoryOption = None,
    as_json: JsonOption = False,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Monte-Carlo η of a placement file, each camera's contribution, and a map."""
    quiet(as_json)
    check_cluster_options(workers, scheduler)
    from camplan.report.placement import read_placement
    from camplan.sizing import check_monte_carlo
    from camplan.suspicious import study_warnings

    if out is not None:
        check_output_folder(out, replaceable=RESULT_FILES)
    with output_lock(out) if out is not None else nullcontext():
        study = load(study_path, max_pairs, max_memory)
        placement = read_placement(placement_path, study)
        check_monte_carlo(samples, len(placement.cameras), max_pairs)
        warnings = [*study_warnings(study), *placement.warnings]
        if k is not None and k > len(placement.cameras):
            warnings.append(f"--k: k = {k} is larger than the {len(placement.cameras)} cameras "
                            f"of the placement; η is 0")
        warn_all(warnings)
        estimate = estimate_eta(study, placement.cameras, samples, seed, k,
                                open_cluster(ctx, workers, scheduler))
        cameras = placement.cameras
        rows = [{"camera": i + 1, "candidate": int(placement.candidate[i]),
                 "type": cameras.camera_types[cameras.type[i]].name,
                 "position": [round(float(v), 3) for v in cameras.position[i]],
                 "yaw_deg": round(float(np.degrees(cameras.yaw[i])), 2),
                 "sees": float(estimate.per_camera[i])} for i in range(len(cameras))]
        summary = {"study": study.name, "placement": str(placement_path),
                   "eta": estimate.eta, "eta_ci": list(estimate.ci), "k": estimate.k,
                   "samples": samples, "seed": seed, "cameras": rows, "warnings": warnings}
        if out is not None:
            with result_folder(out) as staging:
                placement_map(study, cameras, estimate, staging / "map.png",
                              f"{study.name}: {placement_path.name} — {estimate}")
                write_text(staging / "evaluation.json", dumps(summary) + "\n")
    if as_json:
        typer.echo(dumps(summary))
        return
    table = Table(title=f"{study.name}: {placement_path.name} — {estimate}")
    for column in ("camera", "candidate", "type", "position (m)", "yaw (°)", "sees"):
        table.add_column(column)
    for row in rows:
        table.add_row(str(row["camera"]), str(row["candidate"]) if row["candidate"] >= 0
                      else "—", row["type"], str(row["position"]), f"{row['yaw_deg']:.1f}",
                      f"{row['sees']:.1%}")
    console.print(table)


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(evaluate)
