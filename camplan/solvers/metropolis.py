"""``metropolis``: Metropolis sampling of placements (Algorithm 5, §4.2.3), at a fixed temperature.

A chain of placements; each step proposes a random move — exchange a random chosen camera for
a random candidate (optionally one of the ``neighbourhood`` candidates sharing the most target
samples with it), plus random additions/removals when the camera count is free to change —
and accepts it by the standard Metropolis rule on the score change Δ = f(b') − f(b):

    accept if Δ ≥ 0, otherwise with probability exp(Δ / T).

(The pseudo-code's acceptance line, "log u ≤ min(Δh, 1)" with Δh = f'/f, is garbled; the rule
above samples P(b) ∝ exp(f(b) / T). The dissertation's eq. 4.4 target P ∝ f corresponds to
the same rule applied to log f at T = 1; on these objectives that chain barely prefers good
placements, so camplan uses f itself with a calibrated T.) Proposals that would break a
packing constraint (camera limit, budget, groups, forced cameras) are rejected outright, and
every proposal costs O(nnz of the two columns) by the merge walk of `_coverage.move_delta`.

The best placement the chain visits is returned, after (``polish``, default) a best-improvement
exchange descent from it. Temperature: given, or calibrated from the
start (``acceptance``): T = −mean(Δ < 0) / ln(acceptance) over sampled proposals, so that a
typical worsening move is accepted with that probability.

FIX: f = objective. MIN: f = −cost − λ · shortfall (see `_coverage`); only placements meeting
the requirement count as best.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.greedy import greedy_placement
from camplan.solvers.registry import register
from camplan.solvers.swap import _monotone, local_search
from camplan.solvers.termination import Clock

__all__ = ["Chain", "Metropolis", "calibrated_temperature", "start_placement"]

#: Moves per kernel call: between calls the clock is checked and the trace extended.
CHUNK = 20_000
_TRACE_ROWS = 256


class Chain:
    """A Metropolis chain over placements of one problem, run in chunks by the numba kernel.

    ``state``: the current `_coverage.State`; ``best_value`` / `best_placement`: the best
    placement meeting the requirement so far (FIX objective or MIN cost); ``moves``,
    ``accepted``, ``proposals``: counters (proposals = moves that kept packing).
    """

    def __init__(self, problem: Problem, start: np.ndarray, rng: np.ndarray,
                 neighbourhood: int | None = None) -> None:
        self.problem = problem
        self.model = cov.CoverageModel.of(problem)
        self.scoring = self.model.scoring(problem)
        self.score_tuple = self.scoring.as_tuple()
        self.state = cov.State.of(self.model, self.scoring, start)
        self.rng = rng
        n = self.model.n_candidates
        self.best_slots = np.zeros(n, np.int32)
        self.best = np.zeros(4)  # score, removable cameras, found, trace rows
        self.trace_buffer = np.zeros((_TRACE_ROWS, 2))
        if neighbourhood is None:
            self.nb_ptr, self.nb_idx = np.zeros(0, np.int64), np.zeros(0, np.int32)
        else:
            self.nb_ptr, self.nb_idx = self.model.neighbours(int(neighbourhood))
        self.moves = 0
        self.rate = 0.0  # moves per second of the last chunk
        self.accepted = 0
        self.proposals = 0
        self.sense = problem.sense
        self.fixed_size = self.model.fixed_size
        if self.state.sums[0] >= self.scoring.feasible_from:
            self._take_current_as_best()

    def _take_current_as_best(self) -> None:
        state = self.state
        self.best[0] = self.scoring.score(state.sums[0], state.sums[2])
        self.best[1] = state.sizes[0]
        self.best[2] = 1.0
        self.best_slots[:state.sizes[0]] = state.slots[:state.sizes[0]]

    def reset_to(self, placement: np.ndarray) -> None:
        """Continue the chain from ``placement`` (restarts), keeping the best so far."""
        self.state = cov.State.of(self.model, self.scoring, placement)
        if self.state.sums[0] >= self.scoring.feasible_from and (
                not self.best[2] or self.scoring.score(self.state.sums[0], self.state.sums[2])
                > self.best[0] + 1e-9):
            self._take_current_as_best()

    @property
    def found(self) -> bool:
        return bool(self.best[2])

    @property
    def best_value(self) -> float | None:
        """Best objective (FIX) or cost (MIN) met so far."""
        if not self.found:
            return None
        return float(-self.best[0]) if self.sense == "min" else float(self.best[0])

    def best_placement(self) -> np.ndarray:
        n_best = int(self.best[1])
        chosen = np.zeros(self.model.n_candidates, bool)
        chosen[self.best_slots[:n_best]] = True
        chosen |= self.model.forced
        return np.flatnonzero(chosen)

    def current_placement(self) -> np.ndarray:
        return self.state.placement()

    def sample_deltas(self, count: int) -> np.ndarray:
        """Score changes of up to ``count`` random proposals from the current state (nothing
        applied; proposals that break packing are skipped)."""
        deltas = np.zeros(count)
        tries = max(50 * count, 10_000)
        _, _, written = cov.metropolis_chunk(
            tries, 1.0, self.fixed_size, self.rng, self.state.as_tuple(), self.best_slots,
            self.best, self.trace_buffer, deltas, self.model.columns, self.model.rows,
            self.model.packing, self.score_tuple, self.model.threshold, self.nb_ptr, self.nb_idx)
        return deltas[:written]

    def run(self, n_moves: int, temperature: float, clock: Clock, trace: list,
            offset: float = 0.0) -> bool:
        """Up to ``n_moves`` moves at ``temperature``; False when the clock ran out first.

        New best values go to ``trace`` as (seconds, objective, None), the seconds of a move
        inside a chunk interpolated between the chunk's start and end.
        """
        done = 0
        no_deltas = np.zeros(0)
        while done < n_moves:
            if clock.expired():
                return False
            chunk = min(CHUNK, n_moves - done)
            remaining = clock.remaining(floor=0.0)
            if remaining is not None and self.rate:
                # Near the limit, chunks of ~1/4 of the time left (the random sequence does
                # not depend on the chunking, so neither does the answer).
                chunk = min(chunk, max(int(self.rate * remaining / 4), 200))
            started = clock.elapsed()
            self.best[3] = 0.0
            proposals, accepted, _ = cov.metropolis_chunk(
                chunk, float(temperature), self.fixed_size, self.rng, self.state.as_tuple(),
                self.best_slots, self.best, self.trace_buffer, no_deltas, self.model.columns,
                self.model.rows, self.model.packing, self.score_tuple, self.model.threshold,
                self.nb_ptr, self.nb_idx)
            ended = clock.elapsed()
            if ended > started:
                self.rate = chunk / (ended - started)
            for move, score in self.trace_buffer[:int(self.best[3])]:
                seconds = started + (ended - started) * (move + 1) / chunk
                trace.append((offset + seconds, -score if self.sense == "min" else score, None))
            done += chunk
            self.moves += chunk
            self.proposals += int(proposals)
            self.accepted += int(accepted)
        return True


def calibrated_temperature(deltas: np.ndarray, acceptance: float) -> float:
    """T at which the mean worsening Δ is accepted with probability ``acceptance``
    (1.0 when no sampled move worsens the score)."""
    worse = -deltas[deltas < 0]
    if not worse.size:
        return 1.0
    return float(worse.mean() / -math.log(acceptance))


def start_placement(problem: Problem, start: Any, seed: int, stream: int,
                    clock: Clock | None = None) -> np.ndarray:
    """"random" (`_coverage.random_placement` with the seed and stream), "greedy", or given
    candidate indices / a boolean mask."""
    if isinstance(start, str):
        if start == "greedy":
            return greedy_placement(problem, clock=clock).chosen
        if start == "random":
            model = cov.CoverageModel.of(problem)
            return cov.random_placement(problem, model, np.random.default_rng([seed, stream]))
        raise ValueError(f"start must be 'random', 'greedy' or a placement, got {start!r}")
    return np.flatnonzero(problem.mask(start))


def _check_common(max_iterations: Any, neighbourhood: Any, start: Any) -> None:
    if max_iterations is not None and (not isinstance(max_iterations, int) or max_iterations < 0):
        raise ValueError(f"max_iterations must be None or an integer >= 0, got {max_iterations!r}")
    if neighbourhood is not None and (not isinstance(neighbourhood, int) or neighbourhood < 1):
        raise ValueError(f"neighbourhood must be None or an integer >= 1, got {neighbourhood!r}")
    if isinstance(start, str) and start not in ("random", "greedy"):
        raise ValueError(f"start must be 'random', 'greedy' or a placement, got {start!r}")


@register
class Metropolis(Solver):
    """Metropolis sampling at a fixed temperature (Algorithm 5); see the module docstring.

    Parameters
    ----------
    temperature:
        T in objective units (None: calibrated from ``acceptance``).
    acceptance:
        Probability with which a typical (mean) worsening move is accepted when T is
        calibrated; default 0.02.
    moves:
        Proposals to make (default 10^6); ``max_iterations`` overrides it.
    start:
        "random" (default for FIX, as in Algorithm 5), "greedy" (default for MIN), or a
        placement.
    neighbourhood:
        Exchange a camera only for one of the ``neighbourhood`` candidates sharing the most
        target samples with it (None: any candidate).
    polish:
        Finish with a best-improvement exchange descent (`camplan.solvers.swap.local_search`)
        from the best placement sampled (default True; it never makes the answer worse).
    max_iterations:
        Total proposals (overrides ``moves``).

    ``info``: ``temperature``, ``moves``, ``proposals`` (moves that kept packing),
    ``accepted``, ``polish_moves``.
    """

    name = "metropolis"
    capabilities = Capabilities(features=cov.SUPPORTED_FEATURES, randomized=True)

    def __init__(self, temperature: float | None = None, acceptance: float = 0.02,
                 moves: int = 1_000_000, start: Any = None, neighbourhood: int | None = None,
                 polish: bool = True, max_iterations: int | None = None) -> None:
        _check_common(max_iterations, neighbourhood, start)
        if temperature is not None and not (np.isfinite(temperature) and temperature >= 0):
            raise ValueError(f"temperature must be None or a finite number >= 0, "
                             f"got {temperature!r}")
        if not 0 < acceptance < 1:
            raise ValueError(f"acceptance must lie in (0, 1), got {acceptance!r}")
        if not isinstance(moves, int) or moves < 0:
            raise ValueError(f"moves must be an integer >= 0, got {moves!r}")
        self.temperature = temperature
        self.acceptance = acceptance
        self.moves = moves
        self.start = start
        self.neighbourhood = neighbourhood
        self.polish = bool(polish)
        self.max_iterations = max_iterations

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        start = self.start if self.start is not None else (
            "greedy" if problem.sense == "min" else "random")
        placement = start_placement(problem, start, seed, 0, clock)
        chain = Chain(problem, placement, cov.new_rng(seed, 1), self.neighbourhood)
        trace: list = []
        if chain.found:
            trace.append((clock.elapsed(), chain.best_value, None))
        temperature = self.temperature
        if temperature is None:
            temperature = calibrated_temperature(chain.sample_deltas(500), self.acceptance)
        moves = self.moves if self.max_iterations is None else self.max_iterations
        finished = chain.run(moves, temperature, clock, trace)
        best = chain.best_placement() if chain.found else chain.current_placement()
        polish_moves = 0
        if self.polish and finished:
            best, polish_moves, stopped = local_search(problem, best, clock, trace=trace)
            finished = stopped is None
            trace = _monotone(trace, problem.sense)
        info = {"temperature": temperature, "moves": chain.moves, "proposals": chain.proposals,
                "accepted": chain.accepted, "polish_moves": polish_moves}
        return self.finish(problem, clock, best, status="feasible" if finished else "time_limit",
                           trace=trace, info=info)
