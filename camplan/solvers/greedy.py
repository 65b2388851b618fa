"""``greedy``: Algorithm 2 of the dissertation (§4.2.1) for FIX and MIN, with lazy evaluation.

Each step adds the eligible candidate with the largest gain of the surrogate

    F(b) = Σ_j r_j · min(c_j(b), k),   c_j(b) = Σ_i a_ji b_i (coverage counts),

i.e. every sample split into k instances (FIX: r = ρ; MIN: r = 1 when every sample must be
seen k times, ρ with a coverage fraction p). F is monotone submodular, so the gains only
shrink as cameras are added, which makes *lazy evaluation* exact: candidates sit in a priority
queue keyed by their last computed gain (an upper bound on the current one); the top is
re-evaluated, and taken once its fresh gain still beats every stale bound. Both variants order
candidates by (score, gain, −index) and compute a gain by the same kernel, so lazy and plain
greedy choose the same placement (bit for bit with 0/1 matrices and integer weights; with
fractional entries or weights up to rounding ties).

Score: the gain, or gain / cost (cost-benefit ratio) when costs matter — MIN with unequal
costs, FIX with a budget (``cost_benefit`` overrides).

Constraints: forced-in cameras come first; a candidate is eligible when it is not forced out,
none of its location/exactly-one groups holds a camera yet, and after adding it the camera
limit and the budget still leave room for one camera (the cheapest one, for the budget) in
every exactly-one group not yet served. Exactly-one groups that no positive gain filled get
their best member at the end.

Stopping: FIX when the camera limit/budget is exhausted or no gain is positive (with a
penalty σ > 0 the best prefix by exact objective is returned); MIN as soon as the requirement
holds, after which cameras are pruned (``prune``: most expensive / latest first, while the
requirement still holds; out of core the removal deltas read the chosen candidates' blocks).

Bound: for FIX with k = 1, 0/1 coverage, a camera limit and no budget or penalty, the classic
guarantee f ≥ (1 − 1/e)·OPT gives the bound objective / (1 − 1/e); with disjoint location
groups (a matroid) f ≥ OPT / 2 gives 2 · objective. When the greedy stops because nothing can
add coverage, the objective is optimal.
"""

from __future__ import annotations

import heapq
import math
from typing import Any, NamedTuple

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers._gains import (
    Columns,
    Stopped,
    columns_of,
    surrogate_gain,
    surrogate_gains,
    warm_up_kernels,
)
from camplan.solvers._packing import Packing
from camplan.solvers.base import STOPPED, Capabilities, SolveResult
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock, MaxIterations

__all__ = ["Greedy", "GreedyRun", "greedy_placement", "surrogate_gain", "surrogate_gains",
           "warm_up_kernels"]

_ONE_MINUS_INV_E = 1.0 - 1.0 / math.e


class GreedyRun(NamedTuple):
    """The outcome of `greedy_placement`: ``chosen`` (sorted indices), ``order`` (candidates in
    the order they were added, forced-in first), ``trace`` [(seconds, objective, None)],
    ``evaluations`` (gain evaluations of single candidates), ``stopped`` (None,
    "time_limit", "interrupted" or "max_iterations"), ``exhausted`` (True when FIX stopped
    because no gain was positive), ``met`` (MIN: the requirement holds), ``work``
    (`Columns.work`: evaluations, non-zeros read, blocks read)."""

    chosen: np.ndarray
    order: list[int]
    trace: list
    evaluations: int
    stopped: str | None
    exhausted: bool
    met: bool
    work: dict


def _use_ratio(problem: Problem, cost_benefit: bool | None) -> bool:
    if cost_benefit is not None:
        return bool(cost_benefit)
    if problem.sense == "min":
        return bool(np.ptp(problem.costs) > 0) if problem.n_candidates else False
    return problem.budget is not None


def _score(gain: float, cost: float, use_ratio: bool) -> float:
    if not use_ratio:
        return gain
    if cost > 0:
        return gain / cost
    return math.inf if gain > 0 else 0.0


class GreedyState:
    """The cameras a greedy has chosen and what they cover: per-target counts (M,), the
    covered value and the packing; forced-in candidates are added at construction.
    ``order`` lists the candidates in the order they were added; ``columns`` (`Columns`,
    in memory or streamed) computes gains and applies additions; with a ``clock``, a streamed
    pass raises `Stopped` once it expires (after the forced-in cameras)."""

    def __init__(self, problem: Problem, model: cov.CoverageModel, scoring,
                 clock: Clock | None = None) -> None:
        self.columns: Columns = columns_of(problem, model, scoring.row_value)
        self.packing = Packing(problem, model)
        self.counts = np.zeros(model.n_targets)
        self.covered = 0.0
        self.order: list[int] = []
        for candidate in np.flatnonzero(model.forced):
            self.add(int(candidate))
        if clock is not None:  # from here on a streamed pass stops when the clock expires
            self.columns.stop = clock.expired

    def add(self, candidate: int) -> None:
        """Choose ``candidate``."""
        self.covered += self.columns.apply(candidate, 1.0, self.counts)
        self.packing.add(candidate)
        self.order.append(candidate)

    def remove(self, candidate: int) -> None:
        """Give ``candidate`` up again (it stays in ``order``)."""
        self.covered += self.columns.apply(candidate, -1.0, self.counts)
        self.packing.remove(candidate)


def greedy_placement(problem: Problem, lazy: bool = True, cost_benefit: bool | None = None,
                     prune: bool = True, clock: Clock | None = None,
                     max_iterations: int | None = None) -> GreedyRun:
    """Run the greedy of the module docstring on ``problem`` (FIX or MIN).

    ``lazy``: priority queue of stale gains (same answer, fewer evaluations); ``cost_benefit``:
    gain / cost scores (None: automatic); ``prune``: MIN reverse-delete; ``clock`` (time limit)
    and ``max_iterations`` (additions beyond the forced-in cameras) stop early.
    """
    cov.warm_up()
    warm_up_kernels()
    model = cov.CoverageModel.of(problem)
    scoring = model.scoring(problem)
    clock = clock or Clock(None)
    use_ratio = _use_ratio(problem, cost_benefit)
    costs = model.costs
    state = GreedyState(problem, model, scoring, clock)
    packing, counts, order, add = state.packing, state.counts, state.order, state.add
    reader = state.columns

    is_min = problem.sense == "min"
    penalty = model.penalty

    def objective() -> float:
        return packing.cost_sum if is_min else state.covered - penalty * packing.n_chosen

    trace = [(clock.elapsed(), None if is_min else objective(), None)]
    prefix_values = [objective()]
    stopped: str | None = None
    exhausted = False
    steps = 0

    heap: list[tuple[float, float, int]] = []
    fresh_at = np.full(model.n_candidates, -1, np.int64)
    try:  # a streamed pass ends early (`Stopped`) when the clock expires
        if lazy:
            eligible = packing.eligible_mask()
            gains = reader.gains(eligible, counts)
            fresh_at[eligible] = 0
            for candidate in np.flatnonzero(eligible & (gains > 0)):
                gain = float(gains[candidate])
                heap.append((-_score(gain, costs[candidate], use_ratio), -gain,
                             int(candidate)))
            heapq.heapify(heap)
    except Stopped:
        stopped = clock.stop_status()

    while stopped is None:
        if is_min and state.covered >= scoring.feasible_from:
            break
        if max_iterations is not None and steps >= max_iterations:
            stopped = "max_iterations"
            break
        if clock.expired():
            stopped = clock.stop_status()
            break
        try:
            best = _pick(lazy, heap, packing, reader, counts, fresh_at, steps, costs, use_ratio)
            if best >= 0:
                add(best)  # a stop inside leaves ``best`` out of the placement
        except Stopped:
            stopped = clock.stop_status()
            break
        if best < 0:
            exhausted = True
            break
        steps += 1
        prefix_values.append(objective())
        if not is_min:
            trace.append((clock.elapsed(), objective(), None))

    # Exactly-one groups nothing filled: their member with the largest surrogate gain.
    try:
        for group in np.flatnonzero(packing.unserved):
            members = packing.exactly_one_rows.indices[
                packing.exactly_one_rows.indptr[group]:packing.exactly_one_rows.indptr[group + 1]]
            members = np.array([m for m in members if packing.is_eligible(int(m))], np.int64)
            if not members.size:
                continue
            gains = reader.gains_of(members, counts)
            add(int(members[np.lexsort((members, -gains))[0]]))
            prefix_values.append(objective())
    except Stopped:
        stopped = clock.stop_status()

    n_forced = int(model.forced.sum())
    chosen_order = list(order)
    if not is_min and penalty > 0 and not packing.exactly_one.shape[0]:
        # Best prefix by exact objective (ties: fewer cameras).
        keep = int(np.argmax(prefix_values))
        chosen_order = order[:n_forced + keep]
    met = (not is_min) or state.covered >= scoring.feasible_from
    if is_min and prune and met:
        removable = [c for c in order[n_forced:] if model.signature[c] == -1]
        # Most expensive first, then the latest added.
        position = {c: i for i, c in enumerate(order)}
        try:  # out of core, a stop ends the prune: what is left still meets the requirement
            for candidate in sorted(removable, key=lambda c: (-costs[c], -position[c])):
                if state.covered + reader.removal_delta(candidate, counts) \
                        >= scoring.feasible_from:
                    state.remove(candidate)
                    chosen_order.remove(candidate)
        except Stopped:
            stopped = clock.stop_status()
    if is_min:
        trace.append((clock.elapsed(), float(costs[chosen_order].sum()) if met else None, None))
    chosen = np.array(sorted(chosen_order), np.int64)
    return GreedyRun(chosen, chosen_order, trace, reader.evaluations, stopped, exhausted, met,
                     reader.work)


def _pick(lazy: bool, heap: list, packing: Packing, reader: Columns, counts: np.ndarray,
          fresh_at: np.ndarray, steps: int, costs: np.ndarray, use_ratio: bool) -> int:
    """The next candidate: the largest score, then gain, then the smallest index; −1 when no
    eligible candidate has a positive gain."""
    if lazy:
        return _lazy_pick(heap, packing, reader, counts, fresh_at, steps, costs, use_ratio)
    eligible = packing.eligible_mask()
    gains = reader.gains(eligible, counts)
    positive = np.flatnonzero(eligible & (gains > 0))
    if not positive.size:
        return -1
    values = gains[positive]
    scores = np.array([_score(g, c, use_ratio)
                       for g, c in zip(values, costs[positive], strict=True)]) \
        if use_ratio else values
    # Largest score, then largest gain, then smallest index (lexsort: last key is primary).
    return int(positive[np.lexsort((positive, -values, -scores))[0]])


def _lazy_pick(heap: list, packing: Packing, reader: Columns, counts: np.ndarray,
               fresh_at: np.ndarray, steps: int, costs: np.ndarray, use_ratio: bool) -> int:
    """Lazy evaluation: the eligible candidate with the best fresh key (−score, −gain, index),
    or −1. Stale keys bound fresh ones from below (gains only shrink), so a fresh key on top
    of the heap is the best. Stale candidates are re-evaluated ``reader.width`` at a time,
    the width growing ×``reader.growth`` while no fresh key reaches the top (streamed: one
    read of the blocks per batch); a wider batch costs evaluations, never another choice."""
    width = reader.width
    while heap:
        batch: list[int] = []
        while heap and len(batch) < width:
            entry = heapq.heappop(heap)
            candidate = entry[2]
            if not packing.is_eligible(candidate):
                continue  # packing slack only shrinks: never eligible again
            if fresh_at[candidate] == steps:
                if not batch:
                    return candidate
                heapq.heappush(heap, entry)
                break
            batch.append(candidate)
        if not batch:
            return -1
        gains = reader.gains_of(np.array(batch, np.int64), counts)
        fresh_at[batch] = steps
        for candidate, gain in zip(batch, gains.tolist(), strict=True):
            if gain > 0:
                heapq.heappush(heap, (-_score(gain, costs[candidate], use_ratio), -gain,
                                      candidate))
        width *= reader.growth
    return -1


@register
class Greedy(cov.SearchSolver):
    """Greedy (Algorithm 2), lazy by default; see the module docstring.

    Parameters
    ----------
    lazy:
        Lazy evaluation with a priority queue (default); ``False`` runs the plain greedy that
        re-evaluates every candidate at every step — the same placement, slower.
    cost_benefit:
        Rank by gain / cost; None (default) does so for MIN with unequal costs and for FIX
        with a budget.
    prune:
        MIN only: after the requirement holds, drop cameras (most expensive, then latest
        first) that it does not need.
    max_iterations:
        Stop after this many additions (the placement so far is returned).

    An out-of-core problem (FIX or MIN, with any feature above, exactly-one groups too) is
    solved from its blocks (`camplan.solvers._gains.StreamedColumns`: gains, additions and
    the prune's removal deltas) with the same placement as in memory; a time limit or Ctrl-C
    during a streamed pass stops it, the prune too (what it kept still meets the
    requirement).

    ``info``: ``evaluations`` (single-candidate gain evaluations), ``entries`` (non-zeros
    they read), ``blocks_read`` (out of core), ``order`` (additions in order), ``lazy``.
    """

    name = "greedy"
    kernels = (warm_up_kernels,)
    capabilities = Capabilities(features=cov.SUPPORTED_FEATURES | {"out_of_core"},
                                has_bound=True, bound_always=False)

    def __init__(self, lazy: bool = True, cost_benefit: bool | None = None, prune: bool = True,
                 max_iterations: int | None = None) -> None:
        MaxIterations.parse(max_iterations)
        self.lazy = bool(lazy)
        self.cost_benefit = cost_benefit
        self.prune = bool(prune)
        self.max_iterations = max_iterations

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        run = greedy_placement(problem, lazy=self.lazy, cost_benefit=self.cost_benefit,
                               prune=self.prune, clock=clock, max_iterations=self.max_iterations)
        info: dict[str, Any] = {**run.work, "order": run.order, "lazy": self.lazy}
        if run.stopped in STOPPED:
            return self.finish(problem, clock, run.chosen, status=run.stopped, trace=run.trace,
                               message=f"stopped ({run.stopped}) before the greedy finished",
                               info=info)
        message = "stopped at max_iterations" if run.stopped else ""
        if problem.sense == "min" and not run.met:
            message = message or ("the greedy got stuck: no eligible candidate brings the "
                                  "placement closer to the requirement")
        bound = None if run.stopped else _greedy_bound(problem, run, clock)
        status = "feasible"
        result = self.finish(problem, clock, run.chosen, status=status, bound=bound,
                             trace=run.trace, message=message, info=info)
        if result.gap == 0.0 and result.status == "feasible":
            result.status = "optimal"
        return result


def _greedy_bound(problem: Problem, run: GreedyRun, clock: Clock) -> float | None:
    """The approximation-guarantee bound (module docstring), or None when none applies."""
    if problem.sense != "fix" or problem.k != 1 or problem.budget is not None \
            or problem.penalty > 0 or problem.exactly_one.shape[0] or problem.cameras is None:
        return None
    if "fractional" in problem.features:
        return None
    objective = problem.objective(run.chosen)
    groups = problem.groups
    if groups.shape[0] and not np.all(np.asarray(groups.sum(axis=0)).ravel() <= 1):
        return None  # overlapping location groups: no matroid, no guarantee
    if _nothing_left(problem, run):
        return objective
    return 2.0 * objective if groups.shape[0] else objective / _ONE_MINUS_INV_E


def _nothing_left(problem: Problem, run: GreedyRun) -> bool:
    """Every sample any allowed candidate sees is already covered (so the objective is the
    optimum)."""
    allowed = np.ones(problem.n_candidates)
    allowed[problem.forced_out] = 0
    reachable = problem.matrix @ allowed > 0
    return bool(np.all(problem.covered(run.chosen) | ~reachable))
