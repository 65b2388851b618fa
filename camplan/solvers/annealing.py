"""``annealing``: simulated annealing over placements (Algorithm 6, §4.2.3).

Metropolis sampling (`camplan.solvers.metropolis`: random exchange/add/remove moves, accepted
if Δ ≥ 0 and otherwise with probability exp(Δ / T)) run at a sequence of temperatures
T_0 > T_1 > … > T_S = T_end, ``steps_per_temperature`` proposals each (Algorithm 6's
"MetSampling(cam, N, t)"), the best placement ever visited kept.

Temperatures (all in objective units):

- T_0 (``initial_temperature=None``): calibrated from the start — sampled proposals' mean
  worsening |Δ| divided by −ln(``initial_acceptance``), so that a typical worsening move is
  accepted with probability 0.5 at first;
- T_end (``final_temperature=None``): the smallest worsening |Δ| seen in the sample divided by
  ln(1000), so that at the end even the smallest loss is accepted once in a thousand;
- schedule (``cooling``), with S = ⌈ln(T_end / T_0) / ln(``cooling_rate``)⌉ stages:
  "geometric" (default) T_s = T_0 · α^s; "logarithmic" T_s = T_0 / (1 + c · ln(1 + s)) with c
  chosen so that T_S = T_end (fast at first, slow at the end); "linear"
  T_s = T_0 − s (T_0 − T_end) / S.

``restarts`` independent runs (the first from ``start``, the others from random placements —
or all from the greedy placement with ``start="greedy"``, the dissertation's §7.1 idea), then
(``polish``) a best-improvement exchange descent (`camplan.solvers.swap.local_search`) from the
best placement. ``max_iterations`` (total proposals) shrinks ``steps_per_temperature`` so that
every restart still runs its whole schedule; a time limit stops wherever it falls.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers import metropolis
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.metropolis import Chain, calibrated_temperature, check_chain_options
from camplan.solvers.registry import register
from camplan.solvers.swap import local_search
from camplan.solvers.termination import Clock, best_so_far
from camplan.solvers.warm_start import initial_placement

__all__ = ["Annealing", "temperature_schedule"]

COOLING = ("geometric", "logarithmic", "linear")


def temperature_schedule(initial: float, final: float, cooling: str = "geometric",
                         rate: float = 0.9) -> np.ndarray:
    """(S + 1,) temperatures from ``initial`` down to ``final`` (see the module docstring);
    ``rate`` is the geometric factor α that also fixes the number of stages S."""
    if cooling not in COOLING:
        raise ValueError(f"cooling must be one of {COOLING}, got {cooling!r}")
    if initial <= final:
        return np.array([float(initial)])
    stages = max(math.ceil(math.log(final / initial) / math.log(rate)), 1)
    s = np.arange(stages + 1, dtype=np.float64)
    if cooling == "geometric":
        values = initial * rate ** s
        values[-1] = final
    elif cooling == "logarithmic":
        c = (initial / final - 1.0) / math.log(1.0 + stages)
        values = initial / (1.0 + c * np.log1p(s))
    else:
        values = initial - s * (initial - final) / stages
    return values


@register
class Annealing(Solver):
    """Simulated annealing (Algorithm 6); see the module docstring for the schedule.

    Parameters
    ----------
    cooling:
        "geometric" (default), "logarithmic" or "linear".
    cooling_rate:
        Geometric factor α per stage (default 0.9); fixes the number of stages for every
        schedule.
    steps_per_temperature:
        Proposals per stage (None: 20 · N, at least 2000 and at most 50 000).
    initial_temperature, final_temperature:
        T_0 and T_end in objective units (None: calibrated).
    initial_acceptance:
        Acceptance probability of the mean worsening move at T_0 (default 0.5).
    restarts:
        Independent annealing runs (default 5).
    start:
        "random" (default for FIX), "greedy" (default for MIN) or a placement for the first
        run.
    neighbourhood:
        Exchange a camera only with one of the ``neighbourhood`` candidates sharing the most
        target samples with it (None: any).
    polish:
        Finish with a best-improvement exchange descent (default True).
    max_iterations:
        Total proposals over all restarts (the schedule is compressed to fit).

    ``info``: ``initial_temperature``, ``final_temperature``, ``stages``,
    ``steps_per_temperature``, ``moves``, ``accepted``, ``restarts``, ``polish_moves``.
    """

    name = "annealing"
    capabilities = Capabilities(features=cov.SUPPORTED_FEATURES, randomized=True)

    def __init__(self, cooling: str = "geometric", cooling_rate: float = 0.9,
                 steps_per_temperature: int | None = None,
                 initial_temperature: float | None = None,
                 final_temperature: float | None = None, initial_acceptance: float = 0.5,
                 restarts: int = 5, start: Any = None, neighbourhood: int | None = None,
                 polish: bool = True, max_iterations: int | None = None) -> None:
        check_chain_options(max_iterations, neighbourhood, start)
        if cooling not in COOLING:
            raise ValueError(f"cooling must be one of {COOLING}, got {cooling!r}")
        if not 0 < cooling_rate < 1:
            raise ValueError(f"cooling_rate must lie in (0, 1), got {cooling_rate!r}")
        if steps_per_temperature is not None and (not isinstance(steps_per_temperature, int)
                                                  or steps_per_temperature < 1):
            raise ValueError("steps_per_temperature must be None or an integer >= 1")
        for label, value in (("initial_temperature", initial_temperature),
                             ("final_temperature", final_temperature)):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be None or a finite number > 0, got {value!r}")
        if not 0 < initial_acceptance < 1:
            raise ValueError(f"initial_acceptance must lie in (0, 1), got {initial_acceptance!r}")
        if not isinstance(restarts, int) or restarts < 1:
            raise ValueError(f"restarts must be an integer >= 1, got {restarts!r}")
        self.cooling = cooling
        self.cooling_rate = float(cooling_rate)
        self.steps_per_temperature = steps_per_temperature
        self.initial_temperature = initial_temperature
        self.final_temperature = final_temperature
        self.initial_acceptance = float(initial_acceptance)
        self.restarts = restarts
        self.start = start
        self.neighbourhood = neighbourhood
        self.polish = bool(polish)
        self.max_iterations = max_iterations

    def prepare(self) -> None:
        """Compile (or load) the numba kernels before the clock starts."""
        cov.warm_up()
        metropolis.warm_up_kernels()

    def _temperatures(self, chain: Chain) -> tuple[float, float]:
        deltas = chain.sample_deltas(1000)
        worse = -deltas[deltas < -1e-12]
        initial = self.initial_temperature
        if initial is None:
            initial = calibrated_temperature(deltas, self.initial_acceptance)
        final = self.final_temperature
        if final is None:
            final = float(worse.min()) / math.log(1000.0) if worse.size else initial * 1e-3
        return float(initial), float(min(final, initial))

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        start = self.start if self.start is not None else (
            "greedy" if problem.sense == "min" else "random")
        n = problem.n_candidates
        chain = Chain(problem, initial_placement(problem, start, seed, 0, clock),
                      cov.new_rng(seed, 1), self.neighbourhood)
        trace: list = []
        if chain.found:
            trace.append((clock.elapsed(), chain.best_value, None))
        initial, final = self._temperatures(chain)
        schedule = temperature_schedule(initial, final, self.cooling, self.cooling_rate)
        steps = self.steps_per_temperature or int(min(max(20 * n, 2000), 50_000))
        if self.max_iterations is not None:
            steps = max(self.max_iterations // (self.restarts * schedule.size), 1)
            if self.max_iterations < self.restarts * schedule.size:
                steps = 0
        finished = True
        runs = 0
        for restart in range(self.restarts):
            if restart:
                again = "greedy" if isinstance(start, str) and start == "greedy" else "random"
                chain.reset_to(initial_placement(problem, again, seed, restart, clock))
            runs += 1
            for temperature in schedule:
                if not chain.run(steps, float(temperature), clock, trace):
                    finished = False
                    break
            if not finished:
                break
        best = chain.best_placement() if chain.found else chain.current_placement()
        polish_moves = 0
        if self.polish and finished:
            best, polish_moves, stopped = local_search(problem, best, clock, trace=trace)
            finished = stopped is None
        info = {"initial_temperature": initial, "final_temperature": final,
                "stages": int(schedule.size), "steps_per_temperature": steps,
                "moves": chain.moves, "accepted": chain.accepted, "restarts": runs,
                "polish_moves": polish_moves}
        trace = best_so_far(trace, problem.sense)
        return self.finish(problem, clock, best, status="feasible" if finished else "time_limit",
                           trace=trace, info=info)
