"""Run several solvers on one study and evaluate each one's median run (`run_comparison`).

Randomized solvers (`Capabilities.randomized`) run once per seed 0..R−1, the others once (the
seed does not change their answer); the median run's placement is evaluated by Monte Carlo.
`camplan.report.compare.write_reports` turns the `Comparison` into HTML and Markdown.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from camplan.evaluation.monte_carlo import monte_carlo
from camplan.progress import progress_bar
from camplan.solvers import get_solver, solve

__all__ = ["Comparison", "run_comparison"]


@dataclass
class Comparison:
    """What :func:`run_comparison` measured. ``rows``: one dict per solver (``solver``,
    ``objective``, ``bound``, ``gap``, ``seconds``, ``eta``, ``status``, ``runs``);
    ``results``/``estimates``: the median run's result and Monte-Carlo estimate per solver."""

    study: Any
    problem: Any
    rows: list[dict] = field(default_factory=list)
    results: dict = field(default_factory=dict)
    estimates: dict = field(default_factory=dict)


def _median_run(runs: list, sense: str) -> Any:
    """The run whose objective is the (lower) median; runs without a placement sort last."""
    sign = -1 if sense == "fix" else 1
    ordered = sorted(runs, key=lambda r: (r.objective is None,
                                          0 if r.objective is None else sign * r.objective))
    return ordered[(len(ordered) - 1) // 2]


def run_comparison(study: Any, problem: Any, solvers: list[str], repeats: int = 3,
                   time_limit: float | None = 30.0, samples: int = 20_000,
                   progress: bool | None = None) -> Comparison:
    """Run every solver (seeds 0..``repeats``−1 for randomized ones, once for the others) and
    evaluate its median run by Monte Carlo (``samples`` draws)."""
    comparison = Comparison(study, problem)
    # A solver that is not randomized gives the same answer for every seed: one run.
    plans = [(name, repeats if get_solver(name).capabilities.randomized else 1)
             for name in solvers]
    with progress_bar(sum(n for _, n in plans), "solvers", progress) as advance:
        for name, count in plans:
            runs = []
            for seed in range(count):
                runs.append(solve(problem, name, time_limit=time_limit, seed=seed))
                advance()
            median = _median_run(runs, problem.sense)
            bounds = [r.bound for r in runs if r.bound is not None]
            best_bound = (min(bounds) if problem.sense == "fix" else max(bounds)) if bounds \
                else None
            estimate = (monte_carlo(study, median, samples=samples, seed=0, k=problem.k,
                                    map_cell=(study.spec.targets.sampling.spacing or 1) / 2,
                                    progress=False) if median.has_placement else None)
            comparison.results[name], comparison.estimates[name] = median, estimate
            comparison.rows.append({
                "solver": name, "objective": median.objective, "bound": best_bound,
                "gap": median.gap, "seconds": float(np.median([r.seconds for r in runs])),
                "eta": None if estimate is None else estimate.eta, "status": median.status,
                "runs": count, "cameras": int(median.chosen.size),
                "objectives": [r.objective for r in runs]})
    return comparison
