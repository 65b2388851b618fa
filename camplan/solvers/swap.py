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

import functools
from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers._counts import jit, score
from camplan.solvers._packing import can_enter
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock, MaxIterations, best_so_far
from camplan.solvers.warm_start import check_start, initial_placement

__all__ = ["Swap", "local_search"]



# ---------------------------------------------------------------------------- kernels


@jit
def exact_gains(counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """(N,) g_i = Σ_j r_j ([c_j + a_ji ≥ thr] − [c_j ≥ thr]) for every candidate (the ΔW of
    adding it; meaningless, but consistently maintained, for chosen ones). O(nnz)."""
    n = col_ptr.size - 1
    gains = np.zeros(n)
    for i in range(n):
        total = 0.0
        for p in range(col_ptr[i], col_ptr[i + 1]):
            j = col_rows[p]
            if counts[j] < threshold and counts[j] + col_vals[p] >= threshold:
                total += row_value[j]
        gains[i] = total
    return gains


@jit
def best_exchange(fixed_size, state, gains, correction, columns, rows, packing, scoring,
                  threshold, tolerance):
    """The best improving move of the 1-exchange neighbourhood (Algorithm 3).

    Exchanges (remove b, add c) for every removable chosen b and every c; additions and
    removals too unless ``fixed_size`` (additions while below the camera limit). For each b
    the gains after removing b are g_c + correction_c (``correction``: (N,) scratch), summed
    over the samples b sees — only those b's removal uncovers or brings within reach — and
    the candidates seeing them. Returns (Δ, out, into) with −1 for "none"; Δ ≤
    ``tolerance`` means no improving move (then out = into = −2).
    """
    chosen, slots, counts = state.chosen, state.slots, state.counts
    occupancy, sizes, sums = state.occupancy, state.sizes, state.sums
    col_ptr, col_rows, col_vals = columns
    row_ptr, row_cols, row_vals = rows
    signature, max_cameras = packing.signature, packing.max_cameras
    row_value, camera_term = scoring.row_value, scoring.camera_term
    n = chosen.size
    base = score(sums[0], sums[2], scoring)
    best_delta = tolerance
    best_out = -2
    best_into = -2
    if not fixed_size or sizes[1] < max_cameras:
        for c in range(n):
            if can_enter(c, -1, chosen, occupancy, sums[1], sizes[1], packing):
                delta = score(sums[0] + gains[c], sums[2] + camera_term[c], scoring) - base
                if delta > best_delta:
                    best_delta, best_out, best_into = delta, -1, c
    for s in range(sizes[0]):
        b = slots[s]
        loss = 0.0
        correction[:] = 0.0
        for p in range(col_ptr[b], col_ptr[b + 1]):
            j = col_rows[p]
            value = row_value[j]
            count = counts[j]
            after = count - col_vals[p]
            if value == 0.0 or after >= threshold or count + 1.0 < threshold:
                continue  # still covered without b, or out of reach of any one camera
            was = np.float64(count >= threshold)
            loss += value * was
            # Gains change from [c + a ≥ thr] − was to [c − a_b + a ≥ thr] (now = 0).
            for q in range(row_ptr[j], row_ptr[j + 1]):
                a = row_vals[q]
                correction[row_cols[q]] += value * (
                    np.float64(after + a >= threshold)
                    - np.float64(count + a >= threshold) + was)
        if not fixed_size and signature[b] == -1:
            delta = score(sums[0] - loss, sums[2] - camera_term[b], scoring) - base
            if delta > best_delta:
                best_delta, best_out, best_into = delta, b, -1
        for c in range(n):
            if can_enter(c, b, chosen, occupancy, sums[1], sizes[1], packing):
                covered = sums[0] + gains[c] + correction[c] - loss
                delta = score(covered, sums[2] - camera_term[b] + camera_term[c], scoring) - base
                if delta > best_delta:
                    best_delta, best_out, best_into = delta, b, c
    return best_delta, best_out, best_into


@functools.cache  # once per process: also called inside timed helpers
def warm_up_kernels() -> None:
    """Compile (or load) this module's kernels on a tiny problem."""
    model, scoring, state = cov.tiny()
    gains = exact_gains(state.counts, scoring.row_value, model.threshold, *model.columns)
    for fixed in (True, False):
        best_exchange(fixed, state.as_tuple(), gains, np.zeros(3), model.columns, model.rows,
                      model.packing, scoring.as_tuple(), model.threshold, 1e-9)



def local_search(problem: Problem, start: np.ndarray, clock: Clock,
                 max_iterations: int | None = None, trace: list | None = None,
                 offset: float = 0.0) -> tuple[np.ndarray, int, str | None]:
    """Best-improvement 1-exchange descent from ``start`` (candidate indices).

    Returns (best placement meeting the requirement — ``start`` itself if none —, moves
    applied, None or the limit that stopped it: "time_limit" / "max_iterations"). ``trace``
    gets (seconds, objective, None) after every move (``offset`` is added to the seconds).
    """
    cov.warm_up()
    warm_up_kernels()
    model = cov.CoverageModel.of(problem)
    scoring = model.scoring(problem)
    state = cov.State.of(model, scoring, start)
    score = scoring.as_tuple()
    gains = exact_gains(state.counts, scoring.row_value, model.threshold, *model.columns)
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
        _, out, into = best_exchange(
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
        MaxIterations.parse(max_iterations)
        if not isinstance(restarts, int) or restarts < 1:
            raise ValueError(f"restarts must be an integer >= 1, got {restarts!r}")
        check_start(start)
        self.start = start
        self.max_iterations = max_iterations
        self.restarts = restarts

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()
        warm_up_kernels()

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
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
            initial = initial_placement(problem, start, seed, restart, clock)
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
        trace = best_so_far(trace, problem.sense)
        if stopped == "time_limit":
            return self.finish(problem, clock, best, status="time_limit", trace=trace, info=info)
        message = "stopped at max_iterations" if stopped else ""
        return self.finish(problem, clock, best, status="feasible", trace=trace,
                           message=message, info=info)
