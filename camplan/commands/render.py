"""`camplan render`: the environment and the placed cameras as a glTF scene."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from camplan.commands._common import (
    JsonOption,
    MaxMemoryOption,
    MaxPairsOption,
    PlacementArgument,
    StudyArgument,
    check_suffix,
    dumps,
    finite_option,
    load,
    quiet,
    say,
    warn_all,
)
from camplan.sizing import DEFAULT_MAX_PAIRS


def render(
    study_path: StudyArgument,
    placement_path: PlacementArgument,
    out: Annotated[Path, typer.Option(metavar="FILE.glb", help="glTF file to write (.glb)")]
    = Path("scene.glb"),
    frustum_depth: Annotated[float | None, typer.Option(
        metavar="METRES", callback=finite_option(0, low_open=True),
        help="frustum length, metres (default: from the depth of field)")] = None,
    max_pairs: MaxPairsOption = DEFAULT_MAX_PAIRS,
    max_memory: MaxMemoryOption = None,
    views: Annotated[Path | None, typer.Option(
        metavar="DIR",
        help="also write each camera's ray-cast view to this folder (camera_<n>.png)")] = None,
    as_json: JsonOption = False,
) -> None:
    """The environment and the placed cameras with their view frusta as a glTF scene, and
    with --views each camera's own view."""
    quiet(as_json)
    from camplan.report.placement import read_placement
    from camplan.report.render import export_glb
    from camplan.suspicious import study_warnings

    check_suffix(out, ".glb", "--out")
    study = load(study_path, max_pairs, max_memory)
    placement = read_placement(placement_path, study)
    warnings = [*study_warnings(study), *placement.warnings]
    warn_all(warnings)
    export_glb(out, study.environment, placement.cameras, frustum_depth)
    paths = []
    if views is not None:
        from camplan.report.views import write_views

        paths = write_views(study, placement.cameras, views,
                            edition=study.spec.report.dori_edition)
    if as_json:
        typer.echo(dumps({"study": study.name, "placement": str(placement_path),
                          "scene": str(out), "cameras": len(placement.cameras),
                          "views": [str(path) for path in paths], "warnings": warnings}))
    say(as_json, f"wrote {out} ({len(placement.cameras)} cameras)"
        + (f" and {len(paths)} views in {views}" if views is not None else ""))


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(render)
