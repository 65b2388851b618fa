"""`camplan report`: the installation report (HTML, PDF via headless Chromium) and exports."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Annotated

import typer
import yaml

from camplan.commands._common import (
    JsonOption,
    PlacementArgument,
    SamplesOption,
    SeedOption,
    StudyArgument,
    check_suffix,
    dumps,
    fail,
    load,
    say,
)
from camplan.errors import StudyError


def write_exports(report, folder: Path) -> list[Path]:
    """cameras.dxf, cameras.csv, cameras.geojson and scene.glb of a prepared report."""
    from camplan.report.exports import (
        camera_rows,
        geojson,
        write_csv,
        write_dxf,
        write_geojson,
    )
    from camplan.report.render import export_glb

    study, placement = report.study, report.placement
    rows = camera_rows(placement.cameras, placement.candidate)
    return [write_dxf(folder / "cameras.dxf", study.environment, rows, report.wedges,
                      report.footprints),
            write_csv(folder / "cameras.csv", rows, report.ranges),
            write_geojson(folder / "cameras.geojson", geojson(
                rows, report.wedges, report.footprints, study.spec.report.georeference)),
            export_glb(folder / "scene.glb", study.environment, placement.cameras)]


def report(
    study_path: StudyArgument,
    placement_path: PlacementArgument,
    out: Annotated[Path, typer.Option(help="HTML report to write")] = Path("report.html"),
    pdf: Annotated[Path | None, typer.Option(help="also print it to this PDF (Chromium)")]
    = None,
    exports: Annotated[Path | None, typer.Option(
        help="folder for cameras.dxf, cameras.csv, cameras.geojson, scene.glb")] = None,
    views: Annotated[Path | None, typer.Option(help="folder for each camera's view (PNG)")]
    = None,
    samples: SamplesOption = 20_000,
    seed: SeedOption = 0,
    as_json: JsonOption = False,
) -> None:
    """An installer's report of a placement: η and DORI maps, one section per camera with its
    rendered view, bill of materials, bandwidth and storage; optionally exports."""
    from camplan.report.installation import find_chromium, prepare, print_pdf, write_html
    from camplan.report.placement import read_placement

    check_suffix(out, ".html", "--out")
    check_suffix(pdf, ".pdf", "--pdf")
    if samples <= 0:
        fail(f"--samples: must be positive, got {samples}")
    if pdf is not None and find_chromium() is None:
        fail("--pdf: headless Chromium not found (install chromium or set CAMPLAN_CHROMIUM)")
    study = load(study_path)
    try:
        placement = read_placement(placement_path, study)
    except StudyError as error:
        fail(str(error))
    if len(placement.cameras) == 0:
        fail(f"{placement_path}: cameras: the placement has no cameras")
    document = yaml.safe_load(placement_path.read_text())
    header = {key: value for key, value in document.items() if key != "cameras"}
    header["file"] = placement_path.name
    if header.get("study") not in (None, study.name):
        typer.echo(f"camplan: warning: {placement_path}: study: the placement names study "
                   f"{header['study']!r}, not {study.name!r}", err=True)
    with tempfile.TemporaryDirectory(prefix="camplan-report-") as work:
        prepared = prepare(study, placement, header, Path(work), samples=samples, seed=seed)
        written = [write_html(prepared, out)]
        if pdf is not None:
            try:
                written.append(print_pdf(out, pdf))
            except (RuntimeError, OSError) as error:
                fail(f"--pdf: {error}")
        if views is not None:
            written += copy_views(prepared.views, views)
    if exports is not None:
        written += write_exports(prepared, exports)
    if as_json:
        typer.echo(dumps(summary(prepared, written)))
    say(as_json, "wrote " + ", ".join(str(p) for p in written))


def summary(prepared, written: list[Path]) -> dict:
    """The report's headline numbers for --json."""
    dori, budget, estimate = prepared.dori, prepared.budget, prepared.estimate
    return {"study": prepared.study.name, "cameras": len(prepared.placement.cameras),
            "eta": estimate.eta, "eta_ci": list(estimate.ci), "k": dori.k,
            "dori_edition": dori.scale.title,
            "dori_fractions": dict(zip(dori.scale.labels, dori.fractions.tolist(),
                                       strict=True)),
            "bandwidth_mbit_s": budget.total_mbit_s, "storage_tb": budget.total_storage_tb,
            "files": [str(p) for p in written]}


def copy_views(paths: list[Path], folder: Path) -> list[Path]:
    """Copy rendered views into ``folder`` (atomically, one file each)."""
    from camplan.atomic import atomic_path

    copied = []
    for path in paths:
        with atomic_path(folder / path.name) as temporary:
            temporary.write_bytes(path.read_bytes())
        copied.append(folder / path.name)
    return copied


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(report)
