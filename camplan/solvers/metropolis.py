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

import functools
import math
from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers import swap
from camplan.solvers._counts import (
    _below,
    _uniform,
    addition_delta,
    apply_column,
    apply_move,
    jit,
    score,
)
from camplan.solvers._packing import can_enter
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.registry import register
from camplan.solvers.swap import local_search
from camplan.solvers.termination import Clock, MaxIterations, best_so_far
from camplan.solvers.warm_start import check_start, initial_placement

__all__ = ["Chain", "Metropolis", "calibrated_temperature", "check_chain_options",
           "warm_up_kernels"]



# ---------------------------------------------------------------------------- kernel


@jit
def metropolis_chunk(n_moves, temperature, fixed_size, rng, state, best_slots, best, trace,
                     deltas, columns, rows, packing, scoring, threshold, nb_ptr, nb_idx):
    """Run ``n_moves`` Metropolis proposals at ``temperature`` on ``state``.

    Moves: exchange (a random removable chosen camera for a random candidate — among its
    neighbours ``nb_idx[nb_ptr[out]:nb_ptr[out+1]]`` when ``nb_ptr`` is not empty), and, unless
    ``fixed_size`` (or while below the camera limit), additions and removals. A proposal that
    breaks a packing constraint is rejected outright. Acceptance (standard Metropolis rule):
    Δ = score' − score ≥ 0 always; otherwise with probability exp(Δ / T) (never at T = 0).

    ``best_slots`` (N,) int32 / ``best`` float64 [score, n slots, found]: the best feasible
    state seen (its removable cameras; the forced-in ones are implied). ``trace`` (B, 2)
    float64 gets (move number, score) of every new best while it has room; ``best[3]``
    counts the rows written. With ``deltas`` non-empty nothing is applied: the Δ of the first
    ``deltas.size`` feasible proposals are written there instead (temperature calibration).

    Returns (proposals that kept packing, accepted moves, deltas written).
    """
    chosen, slots, counts = state.chosen, state.slots, state.counts
    occupancy, sizes, sums = state.occupancy, state.sizes, state.sums
    col_ptr, col_rows, col_vals = columns
    signature, max_cameras = packing.signature, packing.max_cameras
    row_value, camera_term = scoring.row_value, scoring.camera_term
    feasible_from = scoring.feasible_from
    n_candidates = chosen.size
    dry_run = deltas.size > 0
    n_deltas = 0
    feasible_proposals = 0
    accepted = 0
    use_neighbours = nb_ptr.size > 0
    no_gains = np.zeros(0)
    for move in range(n_moves):
        u = _uniform(rng)
        if fixed_size:
            kind = 1 if (sizes[1] < max_cameras and u < 0.5) else 0
        else:
            kind = 0 if u < 0.5 else (1 if u < 0.75 else 2)  # 0 exchange, 1 add, 2 remove
        out = -1
        into = -1
        if kind != 1:
            if sizes[0] == 0:
                continue
            out = slots[_below(rng, sizes[0])]
        if kind != 2:
            if use_neighbours and out >= 0:
                degree = nb_ptr[out + 1] - nb_ptr[out]
                if degree == 0:
                    continue
                into = nb_idx[nb_ptr[out] + _below(rng, degree)]
            else:
                into = _below(rng, n_candidates)
            if not can_enter(into, out, chosen, occupancy, sums[1], sizes[1], packing):
                continue
        elif signature[out] != -1:
            continue
        feasible_proposals += 1
        # ΔW by straight passes (faster than the merge walk of move_delta, whose branches
        # mispredict): take ``out`` off the counts, read ``into`` against them, restore.
        change = 0.0
        if out >= 0:
            change = apply_column(out, -1.0, counts, row_value, threshold, col_ptr, col_rows,
                                  col_vals)
        if into >= 0:
            change += addition_delta(into, counts, row_value, threshold, col_ptr, col_rows,
                                     col_vals)
        if out >= 0:
            apply_column(out, 1.0, counts, row_value, threshold, col_ptr, col_rows, col_vals)
        term_change = (camera_term[into] if into >= 0 else 0.0) - \
            (camera_term[out] if out >= 0 else 0.0)
        before = score(sums[0], sums[2], scoring)
        after = score(sums[0] + change, sums[2] + term_change, scoring)
        delta = after - before
        if dry_run:
            deltas[n_deltas] = delta
            n_deltas += 1
            if n_deltas == deltas.size:
                break
            continue
        if delta < 0.0:
            if temperature <= 0.0 or _uniform(rng) >= math.exp(delta / temperature):
                continue
        accepted += 1
        apply_move(out, into, state, no_gains, columns, rows, packing, scoring, threshold)
        if sums[0] >= feasible_from and (best[2] == 0.0 or after > best[0] + 1e-9):
            best[0] = after
            best[1] = sizes[0]
            best[2] = 1.0
            best_slots[:sizes[0]] = slots[:sizes[0]]
            written = np.int64(best[3])
            if written < trace.shape[0]:
                trace[written, 0] = move
                trace[written, 1] = after
                best[3] += 1.0
    return feasible_proposals, accepted, n_deltas


@functools.cache  # once per process: also called inside timed helpers
def warm_up_kernels() -> None:
    """Compile (or load) this module's kernel (and swap's, for the polish) on a tiny problem."""
    swap.warm_up_kernels()
    model, scoring, state = cov.tiny()
    empty = np.zeros(0, np.int64)
    for fixed in (True, False):
        for deltas, nb_ptr, nb_idx in ((np.zeros(0), empty, np.zeros(0, np.int32)),
                                       (np.zeros(3), np.zeros(4, np.int64),
                                        np.zeros(2, np.int32))):
            metropolis_chunk(10, 1.0, fixed, cov.new_rng(0), state.as_tuple(),
                             np.zeros(3, np.int32), np.zeros(4), np.zeros((4, 2)), deltas,
                             model.columns, model.rows, model.packing, scoring.as_tuple(),
                             model.threshold, nb_ptr, nb_idx)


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
        _, _, written = metropolis_chunk(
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
            proposals, accepted, _ = metropolis_chunk(
                chunk, float(temperature), self.fixed_size, self.rng, self.state.as_tuple(),
                self.best_slots, self.best, self.trace_buffer, no_deltas, self.model.columns,
                self.model.rows, self.model.packing, self.score_tuple, self.model.threshold,
                self.nb_ptr, self.nb_idx)
            ended = clock.elapsed()
            if ended > started:
                self.rate = chunk / (ended - started)
            for move, value in self.trace_buffer[:int(self.best[3])]:
                seconds = started + (ended - started) * (move + 1) / chunk
                trace.append((offset + seconds, -value if self.sense == "min" else value, None))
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


def check_chain_options(max_iterations: Any, neighbourhood: Any, start: Any) -> None:
    """The options metropolis and annealing share: ``max_iterations``, ``neighbourhood``,
    ``start``."""
    MaxIterations.parse(max_iterations)
    if neighbourhood is not None and (not isinstance(neighbourhood, int) or neighbourhood < 1):
        raise ValueError(f"neighbourhood must be None or an integer >= 1, got {neighbourhood!r}")
    check_start(start)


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
        check_chain_options(max_iterations, neighbourhood, start)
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
        warm_up_kernels()

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        start = self.start if self.start is not None else (
            "greedy" if problem.sense == "min" else "random")
        placement = initial_placement(problem, start, seed, 0, clock)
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
            trace = best_so_far(trace, problem.sense)
        info = {"temperature": temperature, "moves": chain.moves, "proposals": chain.proposals,
                "accepted": chain.accepted, "polish_moves": polish_moves}
        return self.finish(problem, clock, best, status="feasible" if finished else "time_limit",
                           trace=trace, info=info)
