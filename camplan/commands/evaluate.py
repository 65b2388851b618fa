"""`camplan evaluate`: the Monte-Carlo η of a placement file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from camplan.atomic import write_text
from camplan.commands._cluster import SchedulerOption, WorkersOption, open_cluster
from camplan.commands._common import (
    JsonOption,
    PlacementArgument,
    SamplesOption,
    SeedOption,
    StudyArgument,
    console,
    dumps,
    estimate_eta,
    fail,
    load,
    placement_map,
)
from camplan.errors import StudyError


def evaluate(
    ctx: typer.Context,
    study_path: StudyArgument,
    placement_path: PlacementArgument,
    samples: SamplesOption = 100_000,
    seed: SeedOption = 0,
    k: Annotated[int | None, typer.Option(help="coverage multiplicity")] = None,
    out: Annotated[Path | None, typer.Option(help="folder for map.png and evaluation.json")]
    = None,
    as_json: JsonOption = False,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Monte-Carlo η of a placement file, each camera's contribution, and a map."""
    from camplan.report.placement import read_placement

    client = open_cluster(ctx, workers, scheduler)
    study = load(study_path)
    try:
        placement = read_placement(placement_path, study)
    except StudyError as error:
        fail(str(error))
    if samples <= 0:
        fail(f"--samples: must be positive, got {samples}")
    estimate = estimate_eta(study, placement.cameras, samples, seed, k, client)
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
        placement_map(study, cameras, estimate, out / "map.png",
                       f"{study.name}: {placement_path.name} — {estimate}")
        write_text(out / "evaluation.json", dumps(summary) + "\n")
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
