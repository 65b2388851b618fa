"""Solver comparison reports: one study, several solvers, one HTML page and its Markdown twin.

The runs come from `camplan.evaluation.comparison.run_comparison`. The table gives, per
solver, the median objective and seconds over its runs, the best bound, the gap of the median
run and the Monte-Carlo η of the median run's placement. Figures: convergence traces, objective
and time bars, and every solver's placement map side by side.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from camplan.atomic import atomic_path, write_text
from camplan.evaluation.comparison import Comparison
from camplan.report.plots import plot_placement, plot_solver_bars, plot_traces


def _save(figure, path: Path) -> Path:
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=110)
    plt.close(figure)
    return path


def _figures(comparison: Comparison, out: Path) -> dict[str, Path]:
    figures = {}
    figure, ax = plt.subplots(figsize=(8, 4.5))
    plot_traces(comparison.results, ax=ax)
    ax.set_title("convergence (solid: objective, dotted: bound)")
    figures["convergence"] = _save(figure, out / "convergence.png")
    figure, ax = plt.subplots(figsize=(8, 4))
    plot_solver_bars(comparison.rows, ax=ax)
    ax.set_title("objective (median run) and seconds")
    figures["bars"] = _save(figure, out / "bars.png")
    study, names = comparison.study, list(comparison.results)
    columns = min(3, len(names))
    rows = int(np.ceil(len(names) / columns))
    figure, axes = plt.subplots(rows, columns, figsize=(6 * columns, 5 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        result, estimate = comparison.results[name], comparison.estimates[name]
        plot_placement(study.environment, study.candidates.subset(result.chosen), study.targets,
                       None if estimate is None else estimate.map, ax=ax, footprints=False,
                       title=f"{name}: objective {result.objective}, "
                             f"η {'—' if estimate is None else f'{estimate.eta:.3f}'}")
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    figures["placements"] = _save(figure, out / "placements.png")
    return figures


def _fmt(value: Any, percent: bool = False) -> str:
    if value is None:
        return "—"
    if percent:
        return f"{value:.2%}"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


HEADER = ["solver", "objective (median)", "bound (best)", "gap", "seconds (median)",
          "cameras", "η (Monte Carlo)", "status", "runs"]


def _table_rows(comparison: Comparison) -> list[list[str]]:
    return [[row["solver"], _fmt(row["objective"]), _fmt(row["bound"]),
             _fmt(row["gap"], percent=True), f"{row['seconds']:.3f}", str(row["cameras"]),
             _fmt(row["eta"]), row["status"], str(row["runs"])] for row in comparison.rows]


def write_reports(comparison: Comparison, out: str | Path) -> tuple[Path, Path]:
    """Write ``report.html`` (self-contained: PNGs embedded) and ``report.md`` (PNGs beside
    it) into ``out``; returns both paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures = _figures(comparison, out)
    study, problem = comparison.study, comparison.problem
    intro = (f"Study **{study.name}** — {study.spec.description or ''}. Problem: "
             f"{problem.sense.upper()}_CAM, k = {problem.k}"
             f"{f', m = {problem.cameras}' if problem.cameras is not None else ''}, "
             f"{problem.n_targets:,} target samples × {problem.n_candidates:,} candidates.")
    rows = _table_rows(comparison)
    markdown = "\n".join([
        f"# Solver comparison — {study.name}", "", intro, "",
        "| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER),
        *["| " + " | ".join(row) + " |" for row in rows], "",
        "![convergence](convergence.png)", "", "![objective and seconds](bars.png)", "",
        "![placements](placements.png)", ""])
    md_path = write_text(out / "report.md", markdown)

    def embedded(path: Path, alt: str) -> str:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f'<figure><img alt="{alt}" src="data:image/png;base64,{data}"></figure>'

    cells = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                    for row in rows)
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>camplan — solver comparison — {html.escape(study.name)}</title>
<style>body{{font-family:system-ui,sans-serif;margin:2rem auto;max-width:1200px;color:#222}}
table{{border-collapse:collapse;margin:1rem 0}}td,th{{border:1px solid #ccc;padding:.3rem .6rem;
text-align:right}}td:first-child,th:first-child{{text-align:left}}th{{background:#f3f3f3}}
img{{max-width:100%}}figure{{margin:1rem 0}}</style></head><body>
<h1>Solver comparison — {html.escape(study.name)}</h1>
<p>{html.escape(intro.replace("**", ""))}</p>
<table><thead><tr>{"".join(f"<th>{html.escape(h)}</th>" for h in HEADER)}</tr></thead>
<tbody>{cells}</tbody></table>
<h2>Convergence</h2>{embedded(figures["convergence"], "convergence traces")}
<h2>Objective and time</h2>{embedded(figures["bars"], "objective and seconds per solver")}
<h2>Placements</h2>{embedded(figures["placements"], "placement maps")}
</body></html>
"""
    html_path = write_text(out / "report.html", page)
    return html_path, md_path
