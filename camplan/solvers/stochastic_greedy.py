"""``stochastic-greedy``: "lazier than lazy greedy" (Mirzasoleiman et al., AAAI 2015) for FIX.

Each step draws a uniform random sample R of s = ⌈(n / m) · ln(1/ε)⌉ of the eligible
candidates (n candidates, m the camera limit) and adds the one in R with the largest gain of
greedy's surrogate F(b) = Σ_j r_j · min(c_j(b), k) (see :mod:`camplan.solvers.greedy`). When
no candidate of R has a positive gain, that step evaluates every eligible candidate, so the
run stops only when nothing can add coverage.

Guarantee (for a monotone submodular objective under a cardinality limit m): in expectation
F(b) ≥ (1 − 1/e − ε) · OPT_F, with O(n · ln(1/ε)) gain evaluations in all, independent of m.
It holds for F, the truncated objective Σ_j r_j · min(k, c_j): for k = 1 that is the covered
weight itself; for k ≥ 2 the "seen ≥ k times" objective is not submodular, and the guarantee
is on F only, not on the number of samples seen k times. It holds in expectation, not for
every run, so no bound is reported; and it is for a cardinality limit: with location groups or
a budget the rule below still gives a feasible placement but no guarantee.

Lazy evaluation inside the sample (``lazy``, default; the paper's remark that stochastic
greedy combines with lazy updates): every candidate keeps its last computed gain, an upper
bound on its current one (F is submodular), +inf before its first evaluation. The sample is
scanned in decreasing bound and a candidate is evaluated only while its bound can still beat
the best fresh gain of the sample (ties: the smaller index), so the step picks the same
candidate as evaluating the whole sample — the same placement for the same seed, with fewer
evaluations. That makes large samples (small ε) cheap, which is where the objective gets
close to greedy's.

Constraints: forced-in cameras first; a candidate is eligible as in greedy (`Packing`: not
forced out, its location groups empty, room left under the camera limit and the budget).
The seed fixes the samples, so the same seed gives the same placement. An out-of-core
problem is read block by block (`camplan.solvers._gains.StreamedColumns`), the same
placement as in memory.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers._gains import Columns, Stopped
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.greedy import GreedyState, warm_up_kernels
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock

__all__ = ["StochasticGreedy", "sample_size"]

#: The features it handles (FIX with a camera limit, location groups, a budget, weights; in
#: memory or out of core).
FEATURES = frozenset({"cameras", "budget", "costs", "weights", "groups", "forced", "fractional",
                      "out_of_core"})


def sample_size(n: int, m: int, epsilon: float) -> int:
    """s = ⌈(n / m) · ln(1/ε)⌉, at least 1 and at most n."""
    return int(min(n, max(1, math.ceil(n / max(m, 1) * math.log(1 / epsilon)))))


@register
class StochasticGreedy(Solver):
    """Stochastic greedy; see the module docstring.

    Parameters
    ----------
    epsilon:
        ε in (0, 1): the sample size is ⌈(n / m) ln(1/ε)⌉ (smaller ε, larger samples).
    lazy:
        Lazy evaluation inside each sample (default): the same placement, fewer evaluations.

    ``info``: ``evaluations`` (single-candidate gain evaluations), ``distinct_evaluated``
    (candidates whose gain was computed at least once), ``entries`` (non-zeros they read),
    ``blocks_read`` (out of core), ``sample_size``, ``order``.
    """

    name = "stochastic-greedy"
    capabilities = Capabilities(senses=frozenset({"fix"}), features=FEATURES, randomized=True)

    def __init__(self, epsilon: float = 0.01, lazy: bool = True) -> None:
        if not 0 < float(epsilon) < 1:
            raise ValueError(f"epsilon must lie in (0, 1), got {epsilon!r}")
        self.epsilon = float(epsilon)
        self.lazy = bool(lazy)

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()
        warm_up_kernels()

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        model = cov.CoverageModel.of(problem)
        scoring = model.scoring(problem)
        rng = np.random.default_rng(seed)
        state = GreedyState(problem, model, scoring, clock)
        packing, counts, order, reader = state.packing, state.counts, state.order, state.columns
        n = model.n_candidates
        limit = min(model.max_cameras, n)
        size = sample_size(n, limit, self.epsilon)
        bound = np.full(n, np.inf)  # last computed gain of every candidate (lazy)
        trace = [(clock.elapsed(), state.covered, None)]
        status = "feasible"
        while True:
            if clock.expired():
                status = clock.stop_status()
                break
            eligible = packing.eligible_mask()
            pool = np.flatnonzero(eligible)
            if not pool.size:
                break
            sample = rng.choice(pool, size=min(size, pool.size), replace=False)
            try:  # a streamed pass ends early (`Stopped`) when the clock expires
                best = self._step(sample, eligible, reader, counts, bound)
                if best >= 0:
                    state.add(best)  # a stop inside leaves ``best`` out of the placement
            except Stopped:
                status = clock.stop_status()
                break
            if best < 0:
                break
            trace.append((clock.elapsed(), state.covered - model.penalty * packing.n_chosen,
                          None))
        info: dict[str, Any] = {**reader.work, "sample_size": size, "order": order,
                                "lazy": self.lazy,
                                "distinct_evaluated": int(np.isfinite(bound).sum())}
        message = "" if status == "feasible" else "stopped before the greedy finished"
        return self.finish(problem, clock, np.array(sorted(order), np.int64), status=status,
                           trace=trace, message=message, info=info)

    def _step(self, sample: np.ndarray, eligible: np.ndarray, reader: Columns,
              counts: np.ndarray, bound: np.ndarray) -> int:
        """The candidate this step adds, or −1 when no eligible one has a positive gain."""
        best = (_lazy_best if self.lazy else _best)(sample, reader, counts, bound)
        if best < 0:  # the sample saw nothing: look at every candidate that still might
            look = eligible & (bound > 0)
            gains = reader.gains(look, counts)
            bound[look] = gains[look]
            best = int(np.argmax(gains)) if (gains > 0).any() else -1  # ties: smallest index
        return best


def _best(sample: np.ndarray, reader: Columns, counts: np.ndarray, bound: np.ndarray) -> int:
    """The sample's candidate with the largest positive gain (ties: smallest index), or −1;
    every candidate of the sample evaluated."""
    sample = np.sort(sample)
    gains = reader.gains_of(sample, counts) if sample.size else np.zeros(0)
    bound[sample] = gains
    if not sample.size or gains.max() <= 0:
        return -1
    return int(sample[np.argmax(gains)])


def _lazy_best(sample: np.ndarray, reader: Columns, counts: np.ndarray,
               bound: np.ndarray) -> int:
    """`_best` by lazy evaluation: candidates in decreasing bound (then increasing index),
    evaluated ``reader.width`` at a time while a bound can still beat the best fresh gain."""
    sample = sample[np.lexsort((sample, -bound[sample]))]
    best, best_gain, at = -1, 0.0, 0
    width = reader.width
    while at < sample.size:
        top = bound[sample[at]]
        if top < best_gain or (top == best_gain and (best < 0 or sample[at] > best)):
            break  # nothing left can beat the incumbent (bounds are sorted)
        batch = sample[at:at + width]
        gains = reader.gains_of(batch, counts)
        bound[batch] = gains
        for candidate, gain in zip(batch.tolist(), gains.tolist(), strict=True):
            if gain > best_gain or (gain == best_gain and gain > 0 and candidate < best):
                best, best_gain = candidate, gain
        at += batch.size
        width *= reader.growth
    return best
