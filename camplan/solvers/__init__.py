"""Interchangeable solvers for a `camplan.Problem`, registered by name (DESIGN.md §4).

    result = camplan.solvers.solve(problem, solver="bip", time_limit=60, seed=0)
    camplan.solvers.available()   # {"bip": (True, ""), "bip-cbc": (False, "needs pulp ..."), ...}

Every module of this package that does not start with an underscore is imported on first use
and registers its solvers with `register`; a module that fails to import disables only its own
solvers (`available` says why). Backends are imported lazily inside each solver.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any

from camplan.problems import Problem
from camplan.solvers.base import (
    _REGISTRY,
    STATUSES,
    Capabilities,
    Clock,
    Solver,
    SolveResult,
    SolverUnavailableError,
    UnsupportedProblemError,
    register,
)
from camplan.solvers.base import get_solver as _get_solver

__all__ = [
    "STATUSES",
    "Capabilities",
    "Clock",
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

_BROKEN_MODULES: dict[str, str] = {}
_discovered = False


def _discover() -> None:
    """Import every public module of the package once, so that their solvers register."""
    global _discovered
    if _discovered:
        return
    _discovered = True
    for module in pkgutil.iter_modules(__path__):
        if module.name.startswith("_") or module.name == "base":
            continue
        try:
            importlib.import_module(f"{__name__}.{module.name}")
        except Exception as error:  # a broken module must not take the other solvers down
            _BROKEN_MODULES[module.name] = f"{type(error).__name__}: {error}"


def registered() -> list[str]:
    """Names of all registered solvers, sorted."""
    _discover()
    return sorted(_REGISTRY)


def available() -> dict[str, tuple[bool, str]]:
    """For every solver: (can it run here, why not). Modules that failed to import appear as
    ``"<module> (module)"`` entries."""
    _discover()
    status = {name: _REGISTRY[name].is_available() for name in sorted(_REGISTRY)}
    for module, error in _BROKEN_MODULES.items():
        status[f"{module} (module)"] = (
            False, f"camplan.solvers.{module} failed to import: {error}"
        )
    return status


def get_solver(name: str) -> type[Solver]:
    """The solver class registered as ``name`` (ValueError listing the names otherwise)."""
    _discover()
    return _get_solver(name)


def solve(problem: Problem, solver: str = "auto", time_limit: float | None = None, seed: int = 0,
          bound: str | None = None, **options: Any) -> SolveResult:
    """Solve ``problem`` with the solver registered as ``solver``.

    ``options`` configure the solver (see each solver class, e.g. `bip.Bip`); ``time_limit`` in
    seconds covers the solve (the bound below has its own); ``seed`` makes randomized solvers
    reproducible. ``bound`` ("lp" or "sdp") also computes that relaxation's bound and gives
    the result the tightest of it and its own (`camplan.solvers.bounds.attach_bound`; "sdp"
    tries the LP too), so a heuristic's answer carries a proven gap.
    """
    _discover()
    result = get_solver(solver)(**options).solve(problem, time_limit=time_limit, seed=seed)
    if bound is not None:
        from camplan.solvers.bounds import METHODS, attach_bound

        if bound not in METHODS:
            raise ValueError(f"bound must be one of {', '.join(METHODS)}, not {bound!r}")
        # The SDP is tighter in theory, but its safe dual bound can be loose when SCS stops
        # early on a large model; the LP bound is cheap, so the result keeps the best of both.
        for method in ("lp", bound) if bound == "sdp" else (bound,):
            attach_bound(result, problem, method, time_limit=time_limit)
    return result
