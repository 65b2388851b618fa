"""The summary of an optimisation run: the dict written as ``summary.json`` and its Markdown
twin ``summary.md`` (quantities as in the README: objective, bound, gap, status, seconds, η)."""

from __future__ import annotations

from typing import Any


def optimize_summary(study, solver: str, problem, result, samples: int, seed: int,
                     warnings: list[str]) -> dict[str, Any]:
    """Plain numbers of one solve (η filled in later by `add_eta`)."""
    return {"study": study.name, "solver": solver, "problem": repr(problem),
            "sense": problem.sense, "k": problem.k, "status": result.status,
            "cameras": int(result.chosen.size), "chosen": result.chosen.tolist(),
            "objective": result.objective, "bound": result.bound, "gap": result.gap,
            # who proved the bound: the solver, or the relaxation --bound asked for
            "bound_by": result.info.get("bound_method", result.solver if result.bound
                                        is not None else None),
            "seconds": result.seconds, "eta": None, "eta_ci": None, "samples": samples,
            "seed": seed, "warnings": list(warnings)}


def add_eta(summary: dict[str, Any], estimate) -> dict[str, Any]:
    """The summary with the Monte-Carlo η and its 95 % interval."""
    return {**summary, "eta": estimate.eta, "eta_ci": list(estimate.ci)}


def summary_markdown(summary: dict[str, Any]) -> str:
    """``summary.md``: a table of the run's quantities, its warnings and the map."""
    lines = [f"# {summary['study']} — {summary['solver']}", "", "| quantity | value |",
             "|---|---|"]
    shown = dict(summary)
    if summary["gap"] is not None:
        shown["gap"] = f"{summary['gap']:.2%}"
    if summary["eta_ci"] is not None:
        shown["eta_ci"] = "{:.4f}–{:.4f}".format(*summary["eta_ci"])
    for key in ("problem", "status", "cameras", "objective", "bound", "bound_by", "gap",
                "seconds", "eta", "eta_ci", "samples", "seed"):
        value = shown[key]
        lines.append(f"| {key} | {f'{value:.6g}' if isinstance(value, float) else value} |")
    if summary.get("warnings"):
        lines += ["", "Warnings:", "", *(f"- {line}" for line in summary["warnings"])]
    return "\n".join(lines) + "\n\n![placement map](map.png)\n"
