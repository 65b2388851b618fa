"""``swap``: the greedy heuristic of Algorithm 3 (§4.2.2) — best improving 1-exchange.

From a random (default, as in the dissertation) or a greedy start, repeatedly carry out the
best improving move of the neighbourhood

- exchange: remove one chosen camera b, add one candidate c (the camera count is kept);
- add / remove one camera — only when the size is free to change (FIX with a penalty σ or a
  budget, MIN), or to fill up to the camera limit;

until no move improves the score (a local optimum) or a limit is hit. FIX maximizes the exact
objective Σ ρ_j x_j − σ Σ b_i; MIN minimizes the cost, with the requirement as a heavy penalty
per unit of shortfall (the start — greedy by default for MIN — meets it, and the best
placement meeting it is returned).

Cost per iteration: the exact gain g_c of every candidate is kept up to date; for each chosen b
the gains after removing b differ only on the samples b sees, so they are corrected by walking
those samples' rows: O(Σ_b nnz(b) · row nnz + m · N) per iteration, not a re-evaluation of
m · N placements. An applied move updates the gains in O(nnz of the two columns · row nnz).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.greedy import greedy_placement
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock

__all__ = ["Swap", "local_search"]


def local_search(problem: Problem, start: np.ndarray, clock: Clock,
                 max_iterations: int | None = None, trace: list | None = None,
                 offset: float = 0.0) -> tuple[np.ndarray, int, str | None]:
    """Best-improvement 1-exchange descent from ``start`` (candidate indices).

    Returns (best placement meeting the requirement — ``start`` itself if none —, moves
    applied, None or the limit that stopped it: "time_limit" / "max_iterations"). ``trace``
    gets (seconds, objective, None) after every move (``offset`` is added to the seconds).
    """
    cov.warm_up()
    model = cov.CoverageModel.of(problem)
    scoring = model.scoring(problem)
    state = cov.State.of(model, scoring, start)
    score = scoring.as_tuple()
    gains = cov.exact_gains(state.counts, scoring.row_value, model.threshold, *model.columns)
    n = model.n_candidates
    correction = np.zeros(n)
    fixed_size = model.fixed_size
    scale = max(float(np.abs(scoring.row_value).sum()), float(np.abs(scoring.camera_term).sum()),
                1.0)
    tolerance = 1e-9 * scale
    is_min = problem.sense == "min"

    def objective() -> float:
        return state.sums[1] if is_min else state.sums[0] - state.sums[2]

    best = state.placement() if state.sums[0] >= scoring.feasible_from else np.asarray(start)
    moves = 0
    stopped = None
    while True:
        if max_iterations is not None and moves >= max_iterations:
            stopped = "max_iterations"
            break
        if clock.expired():
            stopped = "time_limit"
            break
        _, out, into = cov.best_exchange(
            fixed_size, state.as_tuple(), gains, correction, model.columns, model.rows,
            model.packing, score, model.threshold, tolerance)
        if out == -2:
            break
        cov.apply_move(out, into, state.as_tuple(), gains, model.columns, model.rows,
                       model.packing, score, model.threshold)
        moves += 1
        if state.sums[0] >= scoring.feasible_from:
            best = state.placement()
            if trace is not None:
                trace.append((offset + clock.elapsed(), objective(), None))
    return np.asarray(best, np.int64), moves, stopped


@register
class Swap(Solver):
    """Best-improvement exchange heuristic (Algorithm 3); see the module docstring.

    Parameters
    ----------
    start:
        "random" (default for FIX; the dissertation's choice), "greedy" (default for MIN, whose
        random starts are far from cheap) or a placement (candidate indices) to improve.
    max_iterations:
        Stop after this many applied moves.
    restarts:
        Independent descents from fresh random starts (the best is kept); 1 by default.

    ``info``: ``moves`` (applied moves), ``descents``.
    """

    name = "swap"
    capabilities = Capabilities(features=cov.SUPPORTED_FEATURES, randomized=True)

    def __init__(self, start: Any = None, max_iterations: int | None = None,
                 restarts: int = 1) -> None:
        if max_iterations is not None and (not isinstance(max_iterations, int)
                                           or max_iterations < 0):
            raise ValueError(f"max_iterations must be None or an integer >= 0, "
                             f"got {max_iterations!r}")
        if not isinstance(restarts, int) or restarts < 1:
            raise ValueError(f"restarts must be an integer >= 1, got {restarts!r}")
        if isinstance(start, str) and start not in ("random", "greedy"):
            raise ValueError(f"start must be 'random', 'greedy' or a placement, got {start!r}")
        self.start = start
        self.max_iterations = max_iterations
        self.restarts = restarts

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        model = cov.CoverageModel.of(problem)
        start = self.start
        if start is None:
            start = "greedy" if problem.sense == "min" else "random"
        trace: list = []
        best: np.ndarray | None = None
        best_value = None
        total_moves = 0
        stopped = None
        descents = 0
        sign = -1.0 if problem.sense == "min" else 1.0
        for restart in range(self.restarts):
            if restart and clock.expired():
                stopped = "time_limit"
                break
            if isinstance(start, str) and start == "greedy":
                initial = greedy_placement(problem, clock=clock).chosen
            elif isinstance(start, str):
                rng = np.random.default_rng([seed, restart])
                initial = cov.random_placement(problem, model, rng)
            else:
                initial = np.flatnonzero(problem.mask(start))
            budget = None if self.max_iterations is None else self.max_iterations - total_moves
            placement, moves, stopped = local_search(problem, initial, clock, budget, trace)
            total_moves += moves
            descents += 1
            if problem.is_feasible(placement):
                value = sign * problem.objective(placement)
                if best_value is None or value > best_value:
                    best, best_value = placement, value
            if stopped or (not isinstance(start, str) or start == "greedy"):
                break  # a deterministic start gives the same descent again
        if best is None:
            best = placement
        info = {"moves": total_moves, "descents": descents}
        trace = _monotone(trace, problem.sense)
        if stopped == "time_limit":
            return self.finish(problem, clock, best, status="time_limit", trace=trace, info=info)
        message = "stopped at max_iterations" if stopped else ""
        return self.finish(problem, clock, best, status="feasible", trace=trace,
                           message=message, info=info)


def _monotone(trace: list, sense: str) -> list:
    """The best-so-far envelope of a trace across restarts."""
    result = []
    best = None
    for seconds, value, bound in trace:
        if value is None:
            continue
        if best is None or (value < best if sense == "min" else value > best):
            best = value
            result.append((seconds, value, bound))
    return result
