"""The ``camplan`` command line.

Every command reads a study file; bad input prints one line ``camplan: FILE: FIELD: PROBLEM``
to stderr and exits with status 2, writing nothing. Outputs are written atomically.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from camplan.atomic import atomic_path, write_text
from camplan.errors import StudyError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="camplan: where cameras go, how they are aimed, and how good that is.")
console = Console()

StudyArgument = Annotated[Path, typer.Argument(help="study file (YAML)")]
BackendOption = Annotated[str, typer.Option(help="occlusion backend: auto, embree or fcl")]


def _fail(message: str) -> None:
    typer.echo(f"camplan: {message}", err=True)
    raise typer.Exit(2)


def _load(study_path: Path):
    from camplan.study import load_study

    try:
        return load_study(study_path)
    except StudyError as error:
        _fail(str(error))


def _build(study, backend: str):
    try:
        return study.visibility(backend=backend)
    except (ValueError, RuntimeError) as error:
        _fail(f"--backend: {error}")


def _save_plot(vm, study, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from camplan.report import plot_coverage_map

    xmin, ymin, xmax, ymax = study.environment.bounds
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    figure, ax = plt.subplots(figsize=(9, min(max(7 * aspect, 3.5), 9) + 1))
    plot_coverage_map(vm, study.environment, ax=ax, title=title)
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=120)
    plt.close(figure)


def _summary_table(summary: dict, title: str) -> Table:
    table = Table(title=title, show_header=False)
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
    for name, value in rows:
        table.add_row(name, value)
    return table


def _check_suffix(path: Path | None, suffix: str, option: str) -> None:
    if path is not None and path.suffix.lower() != suffix:
        _fail(f"{option}: {path}: expected a {suffix} file")


@app.command()
def visibility(
    study_path: StudyArgument,
    backend: BackendOption = "auto",
    save: Annotated[Path | None, typer.Option("--save", help="write the matrix (.npz)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary as JSON")] = False,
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
        _save_plot(vm, study, plot, f"{study.name}: candidates seeing each position")
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
    else:
        console.print(_summary_table(summary, f"visibility of {study.name}"))


def _markdown_summary(summary: dict) -> str:
    lines = [f"# {summary['study']} — visibility summary", "",
             summary.get("description") or "", "", "| quantity | value |", "|---|---|"]
    lines += [f"| {key} | {value:.4g} |" if isinstance(value, float) else f"| {key} | {value} |"
              for key, value in summary.items() if key not in ("study", "description")]
    return "\n".join(lines) + "\n\n![coverage map](coverage.png)\n"


@app.command()
def run(
    study_path: StudyArgument,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/run"),
    backend: BackendOption = "auto",
) -> None:
    """The main job on one study: matrix, summary and coverage map written under ``--out``."""
    study = _load(study_path)
    vm = _build(study, backend)
    summary = {"study": study.name, "description": study.spec.description, **vm.summary(),
               "k": study.requirement.k, "cameras": study.requirement.cameras,
               "unseen_k_times": int(vm.unseen(study.requirement.k).size)}
    out.mkdir(parents=True, exist_ok=True)
    vm.save(out / "visibility.npz")
    _save_plot(vm, study, out / "coverage.png", f"{study.name}: candidates seeing each position")
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    write_text(out / "summary.md", _markdown_summary(summary))
    console.print(_summary_table(summary, f"visibility of {study.name}"))
    console.print(f"wrote {out}/visibility.npz, summary.json, summary.md, coverage.png")


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
