"""`camplan frames`: one frame for a shared PTZ camera from a request file, drawn and scored."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from camplan.commands._common import JsonOption, check_suffix, dumps, fail, say
from camplan.errors import StudyError

RequestsArgument = Annotated[Path, typer.Argument(help="request file (YAML or JSON)")]


def _read(path: Path):
    """Requests, camera, request ids and the panorama image path of a request file."""
    from camplan.frames.model import Requests, _read_document

    try:
        data = _read_document(path)
        requests, camera = Requests.from_document(data)
    except StudyError as error:
        fail(str(error.with_path(str(path))))
    ids = [str(entry.get("id", i)) for i, entry in enumerate(data["requests"])]
    panorama = data.get("panorama")
    if panorama is not None:
        panorama = (path.parent / str(panorama)).resolve()
        if not panorama.is_file():
            fail(f"{path}: panorama: no such image file {panorama}")
    return requests, camera, ids, panorama


def frames(
    requests_path: RequestsArgument,
    method: Annotated[str, typer.Option(help="algorithm, or auto")] = "auto",
    metric: Annotated[str, typer.Option(help="iou, iom, giom or crr")] = "giom",
    epsilon: Annotated[float | None, typer.Option(help="approximation bound ε in [0, 1)")] = None,
    b: Annotated[float, typer.Option(help="resolution exponent of giom and crr")] = 1.0,
    plot: Annotated[Path | None, typer.Option(help="draw the result to this .png")] = None,
    as_json: JsonOption = False,
) -> None:
    """The frame that best satisfies the requests, each request's satisfaction, optionally
    drawn over the panorama."""
    from camplan import interrupt
    from camplan.frames.api import methods, select
    from camplan.frames.metrics import check_metric

    check_suffix(plot, ".png", "--plot")
    try:
        check_metric(metric, b)
    except StudyError as error:
        fail(f"--{error.field}: {error.problem}")
    if method != "auto" and method not in methods():
        fail(f"--method: unknown method {method!r} (choose auto or one of "
             f"{', '.join(sorted(methods()))})")
    if epsilon is not None and not 0.0 <= epsilon < 1.0:
        fail(f"--epsilon: must be in [0, 1), got {epsilon}")
    requests, camera, ids, panorama = _read(requests_path)
    interrupt.clear()
    with interrupt.stop_on_sigint():
        try:
            result = select(requests, camera, metric=metric, method=method, epsilon=epsilon,
                            b=b)
        except interrupt.Interrupted:
            fail("interrupted (Ctrl-C); nothing written", code=130)
        except StudyError as error:
            fail(f"{requests_path}: {error}")
    if plot is not None:
        _plot(requests, camera, result, ids, panorama, plot)
    summary = {"frame": dict(result.frame._asdict()), "value": result.value,
               "guarantee": result.guarantee, "method": result.method,
               "seconds": result.seconds, "evaluations": result.evaluations,
               "satisfaction": [{"id": i, "s": float(s)}
                                for i, s in zip(ids, result.satisfaction, strict=True)]}
    if as_json:
        typer.echo(dumps(summary))
    table = Table(title=f"camplan frames: {len(requests)} requests, method {result.method}")
    for column in ("request", "satisfaction"):
        table.add_column(column)
    for i, s in zip(ids, result.satisfaction, strict=True):
        table.add_row(i, f"{s:.3f}")
    x, y, z = result.frame
    say(as_json, f"frame x={x:.4g} y={y:.4g} z={z:.4g}  value {result.value:.4f}  "
                 f"guarantee ε={result.guarantee:.3g}  {result.seconds * 1e3:.1f} ms", table)
    if plot is not None:
        say(as_json, f"wrote {plot}")


def _plot(requests, camera, result, ids, panorama, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from camplan.commands._common import save_figure
    from camplan.frames.plot import draw

    ax = draw(requests, camera, result.frame, result.satisfaction, panorama=panorama,
              labels=ids, title=f"{result.method}: value {result.value:.3f}")
    save_figure(ax.figure, path)


def register(app: typer.Typer) -> None:
    """Add this module's command to ``app``."""
    app.command()(frames)
