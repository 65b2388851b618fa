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

Constraints: forced-in cameras first; a candidate is eligible as in greedy (`Packing`: not
forced out, its location groups empty, room left under the camera limit and the budget).
The seed fixes the samples, so the same seed gives the same placement.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.greedy import GreedyState, surrogate_gains, warm_up_kernels
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock

__all__ = ["StochasticGreedy", "sample_size"]

#: The features it handles (FIX with a camera limit, location groups, a budget, weights).
FEATURES = frozenset({"cameras", "budget", "costs", "weights", "groups", "forced", "fractional"})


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

    ``info``: ``evaluations`` (single-candidate gain evaluations), ``sample_size``, ``order``.
    """

    name = "stochastic-greedy"
    capabilities = Capabilities(senses=frozenset({"fix"}), features=FEATURES, randomized=True)

    def __init__(self, epsilon: float = 0.01) -> None:
        if not 0 < float(epsilon) < 1:
            raise ValueError(f"epsilon must lie in (0, 1), got {epsilon!r}")
        self.epsilon = float(epsilon)

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()
        warm_up_kernels()

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        model = cov.CoverageModel.of(problem)
        scoring = model.scoring(problem)
        rng = np.random.default_rng(seed)
        columns, row_value = model.columns, scoring.row_value
        state = GreedyState(problem, model, scoring)
        packing, counts, order = state.packing, state.counts, state.order
        n = model.n_candidates
        limit = min(model.max_cameras, n)
        size = sample_size(n, limit, self.epsilon)
        trace = [(clock.elapsed(), state.covered, None)]
        evaluations = 0
        status = "feasible"
        while True:
            if clock.expired():
                status = clock.stop_status()
                break
            eligible = packing.eligible_mask()
            pool = np.flatnonzero(eligible)
            if not pool.size:
                break
            sample = np.zeros(n, bool)
            sample[rng.choice(pool, size=min(size, pool.size), replace=False)] = True
            gains = surrogate_gains(sample, counts, row_value, model.k, model.threshold,
                                    *columns)
            evaluations += int(sample.sum())
            if not (gains > 0).any():  # the sample saw nothing: look at every candidate
                gains = surrogate_gains(eligible, counts, row_value, model.k, model.threshold,
                                        *columns)
                evaluations += int(pool.size)
                if not (gains > 0).any():
                    break
            state.add(int(np.argmax(gains)))  # ties: the smallest index
            trace.append((clock.elapsed(), state.covered - model.penalty * packing.n_chosen,
                          None))
        info: dict[str, Any] = {"evaluations": evaluations, "sample_size": size,
                                "order": order}
        message = "" if status == "feasible" else "stopped before the greedy finished"
        return self.finish(problem, clock, np.array(sorted(order), np.int64), status=status,
                           trace=trace, message=message, info=info)
