"""``marginal``: the random sampler based on marginal distributions (Algorithm 4, §4.2.3).

Every candidate gets the probability P(b_i = 1) ∝ its single-camera coverage Σ_j ρ_j a_ji
(the dissertation's "number of targets it can observe", weighted). A draw picks cameras one by
one without replacement with these probabilities among the candidates that keep every packing
constraint (exactly-one groups first, then up to the camera limit or budget), is evaluated
exactly, and the best of ``draws`` draws is returned. With a per-camera penalty σ the best
prefix of each draw counts (a draw is an ordered list).

Sampling uses the Gumbel-top-k trick (sorting log P_i + Gumbel noise gives successive draws
without replacement), vectorized in numpy over a chunk of draws, so one draw costs
O(N log N + Σ nnz of its cameras).
"""

from __future__ import annotations

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock

__all__ = ["Marginal", "marginal_probabilities"]

#: Draws per kernel call (the clock is checked between calls) ...
CHUNK = 256
#: ... and at most this many candidate-order entries generated at once (memory).
CHUNK_ELEMENTS = 2_000_000


def marginal_probabilities(problem: Problem) -> np.ndarray:
    """(N,) P(b_i = 1) ∝ Σ_j ρ_j a_ji (0 for forced-out candidates); sums to 1 (all zero when
    no candidate sees anything)."""
    coverage = np.asarray(problem.matrix.T @ problem.weights, dtype=np.float64).ravel()
    coverage[problem.forced_out] = 0.0
    total = coverage.sum()
    return coverage / total if total > 0 else coverage


@register
class Marginal(Solver):
    """Best of N draws from the marginal distribution (Algorithm 4); FIX problems only.

    Parameters
    ----------
    draws:
        N, the number of placements drawn (default 2000); ``max_iterations`` overrides it.
    max_iterations:
        Draws to make (overrides ``draws``).

    ``info``: ``draws`` (made), ``evaluated`` (draws that satisfied every exactly-one group).
    """

    name = "marginal"
    capabilities = Capabilities(senses=frozenset({"fix"}), features=cov.SUPPORTED_FEATURES,
                                randomized=True)

    def __init__(self, draws: int = 2000, max_iterations: int | None = None) -> None:
        if not isinstance(draws, int) or draws < 0:
            raise ValueError(f"draws must be an integer >= 0, got {draws!r}")
        if max_iterations is not None and (not isinstance(max_iterations, int)
                                           or max_iterations < 0):
            raise ValueError(f"max_iterations must be None or an integer >= 0, "
                             f"got {max_iterations!r}")
        self.draws = draws
        self.max_iterations = max_iterations

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        model = cov.CoverageModel.of(problem)
        scoring = model.scoring(problem)
        probability = marginal_probabilities(problem)
        with np.errstate(divide="ignore"):
            log_probability = np.where(probability > 0, np.log(probability), -np.inf)
        base = cov.State.of(model, scoring, np.flatnonzero(model.forced))
        rng = np.random.default_rng([seed, 2])
        best_chosen = base.chosen.copy()
        best = np.zeros(3)  # score, found, trace rows
        trace_buffer = np.zeros((64, 2))
        trace: list = []
        total = self.draws if self.max_iterations is None else self.max_iterations
        # Draw orders are generated CHUNK_ELEMENTS at a time (vectorized Gumbel-top-k).
        chunk_draws = max(1, min(CHUNK, CHUNK_ELEMENTS // max(model.n_candidates, 1)))
        done = evaluated = 0
        finished = True
        while done < total:
            if clock.expired():
                finished = False
                break
            chunk = min(chunk_draws, total - done)
            started = clock.elapsed()
            orders = cov.marginal_orders(log_probability, chunk, rng)
            best[2] = 0.0
            evaluated += cov.marginal_draws(
                orders, log_probability, base.counts, base.sizes, base.sums, base.occupancy,
                base.chosen, best_chosen, best, trace_buffer, model.columns, model.packing,
                scoring.as_tuple(), model.threshold)
            ended = clock.elapsed()
            for draw, score in trace_buffer[:int(best[2])]:
                trace.append((started + (ended - started) * (draw + 1) / chunk, score, None))
            done += chunk
        placement = np.flatnonzero(best_chosen) if best[1] else np.flatnonzero(base.chosen)
        info = {"draws": done, "evaluated": evaluated}
        if not best[1] and total and finished:
            return self.finish(problem, clock, placement, status="error", trace=trace, info=info,
                               message="no draw satisfied every exactly-one group")
        return self.finish(problem, clock, placement,
                           status="feasible" if finished else clock.stop_status(), trace=trace,
                           info=info)
