"""Where a search starts: the one meaning of "greedy", "random" and named-solver starts.

- `initial_placement` — the start of the local searches (swap, metropolis, annealing):
  "greedy" (`camplan.solvers.greedy.greedy_placement`), "random"
  (`camplan.solvers._packing.random_placement`, seeded) or given candidate indices / a mask.
- `warm_start_placement` — the first incumbent of the exact solvers (bip, bip-cbc): a given
  placement, or the answer of a registered solver run first ("greedy" is the greedy solver,
  as everywhere else), with a share of the time left.
- `repair_placement` — the greedy repair of `camplan.solvers._repair` (it also handles the
  optional families), the stand-in when a backend stops without an incumbent or a named
  start does not support the problem.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers._repair import round_and_repair
from camplan.solvers.termination import Clock

__all__ = ["check_start", "check_warm_start", "incumbent_or_repair", "initial_placement",
           "repair_placement", "warm_start_placement"]

STARTS = ("random", "greedy")


def check_start(start: Any) -> None:
    """A local search's ``start`` option: None, "random", "greedy" or a placement."""
    if isinstance(start, str) and start not in STARTS:
        raise ValueError(f"start must be 'random', 'greedy' or a placement, got {start!r}")


def initial_placement(problem: Problem, start: Any, seed: int, stream: int,
                      clock: Clock | None = None) -> np.ndarray:
    """Sorted candidate indices where a local search starts (see the module docstring);
    ``(seed, stream)`` seeds a random start, so restarts differ and repeat."""
    check_start(start)
    if isinstance(start, str):
        if start == "greedy":
            from camplan.solvers.greedy import greedy_placement

            return greedy_placement(problem, clock=clock).chosen
        from camplan.solvers._coverage import CoverageModel
        from camplan.solvers._packing import random_placement

        model = CoverageModel.of(problem)
        return random_placement(problem, model, np.random.default_rng([seed, stream]))
    return np.flatnonzero(problem.mask(start)).astype(np.int64)


def check_warm_start(warm_start: Any, solver: str) -> None:
    """Reject a warm-start name that is not a registered solver (early, listing the names)."""
    if not isinstance(warm_start, str):
        return
    from camplan.solvers.registry import registered

    names = [name for name in registered() if name != solver]
    if warm_start not in names:
        raise ValueError(f"warm_start must be a placement or the name of a solver "
                         f"({', '.join(names)}), got {warm_start!r}")


def repair_placement(problem: Problem) -> np.ndarray:
    """The greedy repair placement (`camplan.solvers._repair.round_and_repair`, no scores)."""
    return round_and_repair(problem)


def incumbent_or_repair(problem: Problem, chosen: Any, status: str,
                        backend: str, warm: Any = None) -> tuple[Any, str]:
    """(placement, message): a backend's incumbent, or — when it stopped without one — the
    warm start ``warm`` it was given, else the repair placement, whichever is feasible first
    (with a message saying so)."""
    if chosen is not None or status not in ("time_limit", "feasible"):
        return chosen, ""
    if warm is not None and problem.is_feasible(warm):
        return warm, f"{backend} had no incumbent when it stopped; its warm start is returned"
    fallback = repair_placement(problem)
    if not problem.is_feasible(fallback):
        return None, ""
    return fallback, f"{backend} had no incumbent when it stopped; the repair placement is returned"


def warm_start_placement(problem: Problem, warm_start: Any, seed: int = 0,
                         clock: Clock | None = None, share: float = 0.2) -> Any:
    """The placement a ``warm_start`` option stands for: the placement itself, or the answer
    of the named solver (given ``share`` of the time left; the repair placement when that
    solver does not support the problem or finds nothing)."""
    if not isinstance(warm_start, str):
        return warm_start
    from camplan.solvers.registry import get_solver

    solver = get_solver(warm_start)
    if not solver.supports(problem)[0]:
        return repair_placement(problem)
    remaining = None if clock is None else clock.remaining()
    limit = None if remaining is None else share * remaining
    result = solver().solve(problem, time_limit=limit, seed=seed)
    return result.chosen if result.has_placement else repair_placement(problem)
