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

import functools
import math

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers._counts import apply_column, jit, score
from camplan.solvers._packing import can_add
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock, MaxIterations

__all__ = ["Marginal", "marginal_probabilities"]



# ---------------------------------------------------------------------------- kernel


@jit
def marginal_draws(orders, log_probability, base_counts, base_sizes, base_sums,
                   base_occupancy, forced_chosen, best_chosen, best, trace, columns, packing,
                   scoring, threshold):
    """Evaluate draws of Algorithm 4 given as candidate orders (D, N) — row d the order in
    which draw d picks cameras (`marginal_orders`: Gumbel-top-k, i.e. successive sampling
    without replacement ∝ P); skipping candidates that break a packing constraint conditions
    each pick on feasibility. Exactly-one groups get their member first, then the others fill
    the camera limit/budget; zero-probability candidates outside exactly-one groups are
    skipped. With a per-camera term the best prefix of each draw counts.

    ``base_*``: the state of the forced-in cameras; ``best_chosen`` (N,) bool and ``best``
    [score, found, trace rows] receive the best draw; ``trace`` (B, 2): (draw, score).
    Returns the number of draws that served every exactly-one group.
    """
    col_ptr, col_rows, col_vals = columns
    member_ptr, member_groups, signature, costs = (packing.member_ptr, packing.member_groups,
                                                   packing.signature, packing.costs)
    row_value, camera_term = scoring.row_value, scoring.camera_term
    n = log_probability.size
    counts = base_counts.copy()
    occupancy = base_occupancy.copy()
    chosen = np.zeros(n, np.bool_)
    picked = np.empty(n, np.int64)
    evaluated = 0
    for draw in range(orders.shape[0]):
        order = orders[draw]
        counts[:] = base_counts
        occupancy[:] = base_occupancy
        chosen[:] = forced_chosen
        n_chosen = base_sizes[1]
        covered = base_sums[0]
        cost_sum = base_sums[1]
        term_sum = base_sums[2]
        n_picked = 0
        for phase in range(2):
            for t in range(n):
                c = order[t]
                if (signature[c] != -1) != (phase == 0):
                    continue
                if phase == 1 and log_probability[c] <= -1e300:
                    continue
                if not can_add(c, chosen, occupancy, cost_sum, n_chosen, packing):
                    continue
                chosen[c] = True
                for p in range(member_ptr[c], member_ptr[c + 1]):
                    occupancy[member_groups[p]] += 1
                n_chosen += 1
                cost_sum += costs[c]
                picked[n_picked] = c
                n_picked += 1
        # Evaluate every prefix (exactly-one members first, they are mandatory).
        n_mandatory = 0
        for t in range(n_picked):
            if signature[picked[t]] != -1:
                n_mandatory += 1
        best_here = -math.inf
        best_length = -1
        for t in range(n_picked):
            c = picked[t]
            covered += apply_column(c, 1.0, counts, row_value, threshold, col_ptr, col_rows,
                                    col_vals)
            term_sum += camera_term[c]
            if t + 1 >= n_mandatory:
                value = score(covered, term_sum, scoring)
                if value > best_here - 1e-12:  # ties: the longer prefix
                    best_here = value
                    best_length = t + 1
        if n_picked == 0 or n_mandatory == 0:
            value = score(base_sums[0], base_sums[2], scoring)
            if best_length < 0 or value > best_here + 1e-9:
                best_here = value
                best_length = 0
        if n_picked < n_mandatory:
            continue
        evaluated += 1
        if best[1] == 0.0 or best_here > best[0] + 1e-9:
            best[0] = best_here
            best[1] = 1.0
            best_chosen[:] = forced_chosen
            for t in range(best_length):
                best_chosen[picked[t]] = True
            written = np.int64(best[2])
            if written < trace.shape[0]:
                trace[written, 0] = draw
                trace[written, 1] = best_here
                best[2] += 1.0
    return evaluated


def marginal_orders(log_probability: np.ndarray, draws: int,
                    rng: np.random.Generator) -> np.ndarray:
    """(draws, N) int64: each row the order of successive draws without replacement with
    probability ∝ exp(log_probability) — the Gumbel-top-k trick (sort log p_i + Gumbel noise,
    descending); zero-probability candidates (−inf) come last, in random order."""
    keys = np.where(np.isfinite(log_probability), log_probability, -1e10) + \
        rng.gumbel(size=(draws, log_probability.size))
    return np.argsort(-keys, axis=1, kind="stable").astype(np.int64)


@functools.cache  # once per process: also called inside timed helpers
def warm_up_kernels() -> None:
    """Compile (or load) this module's kernel on a tiny problem."""
    model, scoring, _ = cov.tiny()
    marginal_draws(np.zeros((2, 3), np.int64), np.zeros(3), np.zeros(4), np.zeros(2, np.int64),
                   np.zeros(3), np.zeros(model.n_groups, np.int32), np.zeros(3, bool),
                   np.zeros(3, bool), np.zeros(3), np.zeros((4, 2)), model.columns,
                   model.packing, scoring.as_tuple(), model.threshold)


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
        MaxIterations.parse(max_iterations)
        self.draws = draws
        self.max_iterations = max_iterations

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()
        warm_up_kernels()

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
            orders = marginal_orders(log_probability, chunk, rng)
            best[2] = 0.0
            evaluated += marginal_draws(
                orders, log_probability, base.counts, base.sizes, base.sums, base.occupancy,
                base.chosen, best_chosen, best, trace_buffer, model.columns, model.packing,
                scoring.as_tuple(), model.threshold)
            ended = clock.elapsed()
            for draw, value in trace_buffer[:int(best[2])]:
                trace.append((started + (ended - started) * (draw + 1) / chunk, value, None))
            done += chunk
        placement = np.flatnonzero(best_chosen) if best[1] else np.flatnonzero(base.chosen)
        info = {"draws": done, "evaluated": evaluated}
        if not best[1] and total and finished:
            return self.finish(problem, clock, placement, status="error", trace=trace, info=info,
                               message="no draw satisfied every exactly-one group")
        return self.finish(problem, clock, placement,
                           status="feasible" if finished else clock.stop_status(), trace=trace,
                           info=info)
