"""Interchangeable solvers for a `camplan.Problem`, registered by name (docs/design.md, "Solvers").

    result = camplan.solvers.solve(problem, solver="bip", time_limit=60, seed=0)
    camplan.solvers.available()   # {"bip": (True, ""), "bip-cbc": (False, "needs pulp ..."), ...}

The interface is in `base` (`Solver`, `Capabilities`, `SolveResult`), the stopping rules and
progress reports in `termination`, the registry in `registry`, the shared preparation of
model-based solvers in `prepare`. Backends are imported lazily inside each solver.
"""

from __future__ import annotations

from typing import Any

from camplan.problems import Problem
from camplan.solvers.base import (
    STATUSES,
    STOPPED,
    Capabilities,
    Solver,
    SolveResult,
    SolverUnavailableError,
    UnsupportedProblemError,
)
from camplan.solvers.registry import available, get_solver, register, registered
from camplan.solvers.termination import Clock, MaxIterations, Progress

__all__ = [
    "STATUSES",
    "STOPPED",
    "Capabilities",
    "Clock",
    "MaxIterations",
    "Progress",
    "SolveResult",
    "Solver",
    "SolverUnavailableError",
    "UnsupportedProblemError",
    "available",
    "get_solver",
    "register",
    "registered",
    "solve",
]


def solve(problem: Problem, solver: str = "bip", time_limit: float | None = None, seed: int = 0,
          bound: str | None = None, progress: Progress | None = None,
          **options: Any) -> SolveResult:
    """Solve ``problem`` with the solver registered as ``solver``.

    ``options`` configure the solver (see each solver class, e.g. `bip.Bip`); ``time_limit`` in
    seconds covers the solve (the bound below has its own); ``seed`` makes randomized solvers
    reproducible; ``progress(seconds, objective, bound)`` is called when the incumbent or the
    bound changes and about once a second. ``bound`` ("lp" or "sdp") also computes that
    relaxation's bound and gives the result the tightest of it and its own
    (`camplan.solvers.bounds.attach_bound`; "sdp" tries the LP too), so a heuristic's answer
    carries a proven gap.
    """
    if bound is not None:
        from camplan.solvers.bounds import METHODS

        if bound not in METHODS:
            raise ValueError(f"bound must be one of {', '.join(METHODS)}, not {bound!r}")
    result = get_solver(solver)(**options).solve(problem, time_limit=time_limit, seed=seed,
                                                 progress=progress)
    if bound is not None:
        from camplan.solvers.bounds import attach_bound

        # The SDP is tighter in theory, but its safe dual bound can be loose when SCS stops
        # early on a large model; the LP bound is cheap, so the result keeps the best of both.
        for method in ("lp", bound) if bound == "sdp" else (bound,):
            attach_bound(result, problem, method, time_limit=time_limit)
    return result
