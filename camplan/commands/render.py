"""`camplan render`: the environment and the placed cameras as a glTF scene."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from camplan.commands._common import (
    PlacementArgument,
    StudyArgument,
    check_suffix,
    console,
    fail,
    load,
)
from camplan.errors import StudyError


def render(
    study_path: StudyArgument,
    placement_path: PlacementArgument,
    out: Annotated[Path, typer.Option(help="glTF file to write (.glb)")] = Path("scene.glb"),
    frustum_depth: Annotated[float | None, typer.Option(help="frustum length, metres")] = None,
) -> None:
    """The environment and the placed cameras with their view frusta as a glTF scene."""
    from camplan.report.placement import read_placement
    from camplan.report.render import export_glb

    check_suffix(out, ".glb", "--out")
    study = load(study_path)
    try:
        placement = read_placement(placement_path, study)
    except StudyError as error:
        fail(str(error))
    export_glb(out, study.environment, placement.cameras, frustum_depth)
    console.print(f"wrote {out} ({len(placement.cameras)} cameras)")


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(render)
