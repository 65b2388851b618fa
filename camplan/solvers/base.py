"""The solver interface: `Solver`, `Capabilities`, `SolveResult` and the registry.

A solver is a `Solver` subclass with a ``name``, declared ``capabilities``, a ``status_map``
from its backend's native statuses to camplan's five, the optional packages it ``requires``
(imported lazily), configuration in ``__init__`` (scikit-learn style) and a ``_solve`` method.
Decorate it with `register` inside any module of `camplan.solvers` and it is found by name:

    @register
    class Greedy(Solver):
        name = "greedy"
        capabilities = Capabilities(exact=False, has_bound=False)

        def _solve(self, problem, time_limit, seed, clock):
            chosen = ...
            return self.finish(problem, clock, chosen, status="feasible")
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from camplan.problems import Problem

__all__ = [
    "STATUSES",
    "Capabilities",
    "Clock",
    "SolveResult",
    "Solver",
    "SolverUnavailableError",
    "UnsupportedProblemError",
    "get_solver",
    "register",
]

#: The statuses every solver reports (the backend's own status is kept in ``info``).
STATUSES = ("optimal", "feasible", "time_limit", "infeasible", "error")

_REGISTRY: dict[str, type[Solver]] = {}


class SolverUnavailableError(RuntimeError):
    """The solver's optional backend is not installed or cannot run here."""


class UnsupportedProblemError(ValueError):
    """The problem uses a sense or feature the solver does not handle."""


@dataclass
class SolveResult:
    """What every solver returns.

    - ``chosen``: (n,) sorted int64 candidate indices (also available as ``selected``);
    - ``objective``: `Problem.objective` of ``chosen`` (None when no placement was found);
    - ``bound``: a proven bound on the optimum (FIX: upper, MIN: lower), None when the solver
      has none; ``gap``: |bound − objective| / |objective| (None without both);
    - ``status``: one of `STATUSES`; ``message``: why, in words, when not obvious;
    - ``seconds``: wall time of the whole call, model building included;
    - ``trace``: [(seconds, objective, bound)] as the search progressed (None = not yet known);
    - ``solver``: the registered name; ``info``: solver specific extras (native status, rows
      after collapsing, node count...).
    """

    chosen: np.ndarray
    objective: float | None
    bound: float | None
    gap: float | None
    status: str
    seconds: float
    trace: list[tuple[float, float | None, float | None]] = field(default_factory=list)
    solver: str = ""
    message: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def selected(self) -> np.ndarray:
        """Alias of ``chosen`` (the name used in the issue's public surface)."""
        return self.chosen

    @property
    def has_placement(self) -> bool:
        """Whether a feasible placement was found."""
        return self.objective is not None

    def trace_array(self) -> np.ndarray:
        """The trace as a (T, 3) float array, NaN where a value was not known yet."""
        return np.array([[np.nan if v is None else v for v in row] for row in self.trace],
                        dtype=np.float64).reshape(-1, 3)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly dict (for ``--json`` output)."""
        return {
            "solver": self.solver, "status": self.status, "chosen": self.chosen.tolist(),
            "objective": self.objective, "bound": self.bound, "gap": self.gap,
            "seconds": self.seconds, "message": self.message,
            "trace": [list(row) for row in self.trace],
            "info": {k: v for k, v in self.info.items()
                     if isinstance(v, str | int | float | bool | type(None))},
        }

    def __repr__(self) -> str:
        bound = "None" if self.bound is None else f"{self.bound:.6g}"
        objective = "None" if self.objective is None else f"{self.objective:.6g}"
        return (f"SolveResult(solver={self.solver!r}, status={self.status!r}, "
                f"objective={objective}, bound={bound}, cameras={self.chosen.size}, "
                f"seconds={self.seconds:.3f})")


@dataclass(frozen=True)
class Capabilities:
    """What a solver can handle and promise (checked before it runs).

    ``senses``: subset of {"min", "fix"}; ``features``: the `Problem.FEATURES` it handles;
    ``exact``: returns an optimum (up to its relative ``gap`` option) when it finishes;
    ``has_bound``: reports a proven bound; ``deterministic``: the same seed gives the same
    answer; ``time_limit``: honours ``time_limit``.
    """

    senses: frozenset[str] = frozenset({"min", "fix"})
    features: frozenset[str] = Problem.FEATURES
    exact: bool = False
    has_bound: bool = False
    deterministic: bool = True
    time_limit: bool = True


class Clock:
    """Wall time since the solve started, and what is left of the time limit."""

    def __init__(self, time_limit: float | None) -> None:
        self.start = time.perf_counter()
        self.time_limit = time_limit

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self, floor: float = 0.01) -> float | None:
        """Seconds left (at least ``floor``), or None without a limit."""
        if self.time_limit is None:
            return None
        return max(self.time_limit - self.elapsed(), floor)

    def expired(self) -> bool:
        return self.time_limit is not None and self.elapsed() >= self.time_limit


class Solver:
    """Base class of every solver; see the module docstring for how to add one."""

    name: ClassVar[str] = ""
    capabilities: ClassVar[Capabilities] = Capabilities()
    status_map: ClassVar[Mapping[str, str]] = {}
    #: (import name, pip name) of optional packages the solver needs.
    requires: ClassVar[tuple[tuple[str, str], ...]] = ()

    def __init__(self, **options: Any) -> None:
        if options:
            raise TypeError(f"solver {self.name!r} got unknown options {sorted(options)}")

    @classmethod
    def is_available(cls) -> tuple[bool, str]:
        """(True, "") when the solver can run here, else (False, why and how to fix it)."""
        for module, package in cls.requires:
            try:
                importlib.import_module(module)
            except Exception as error:  # ImportError, or a broken binary wheel
                return False, (f"solver {cls.name!r} needs the optional package {package!r} "
                               f"(pip install {package}): {error}")
        return True, ""

    @classmethod
    def supports(cls, problem: Problem) -> tuple[bool, str]:
        """(True, "") when the solver handles the problem's sense and features."""
        if problem.sense not in cls.capabilities.senses:
            return False, f"solver {cls.name!r} does not solve {problem.sense.upper()} problems"
        missing = problem.features - cls.capabilities.features
        if missing:
            return False, f"solver {cls.name!r} does not support {', '.join(sorted(missing))}"
        return True, ""

    def solve(self, problem: Problem, time_limit: float | None = None,
              seed: int = 0) -> SolveResult:
        """Solve ``problem``; the result is also kept in ``self.result_``.

        Raises `SolverUnavailableError` when the backend is missing, `UnsupportedProblemError`
        for a sense/feature the solver lacks, `camplan.problems.UnreachableSamplesError` for a
        MIN problem with samples no placement can see k times.
        """
        if not isinstance(problem, Problem):
            raise TypeError(f"solvers take a camplan.Problem, got {type(problem).__name__}")
        if time_limit is not None and (not np.isfinite(time_limit) or time_limit < 0):
            raise ValueError(f"time_limit must be None or a finite number >= 0, got {time_limit!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        ok, why = self.is_available()
        if not ok:
            raise SolverUnavailableError(why)
        ok, why = self.supports(problem)
        if not ok:
            raise UnsupportedProblemError(why)
        problem.check_reachable()
        clock = Clock(time_limit)
        result = self._solve(problem, time_limit, int(seed), clock)
        result.seconds = clock.elapsed()
        result.solver = self.name
        self.result_ = result
        return result

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        raise NotImplementedError

    def finish(self, problem: Problem, clock: Clock, chosen: Any, status: str,
               bound: float | None = None, trace: list | None = None, message: str = "",
               info: dict[str, Any] | None = None) -> SolveResult:
        """Build the result: evaluate ``chosen`` exactly, check it, tighten and check the bound.

        A placement that violates a constraint is never reported as a solution: with status
        optimal/feasible it becomes "error", with time_limit it is reported without objective.
        """
        if status not in STATUSES:
            raise ValueError(f"unknown status {status!r}")
        chosen_array = (np.zeros(0, np.int64) if chosen is None
                        else np.flatnonzero(problem.mask(chosen)).astype(np.int64))
        objective = None
        if chosen is not None and status not in ("infeasible", "error"):
            feasibility = problem.is_feasible(chosen_array)
            if feasibility:
                objective = problem.objective(chosen_array)
            else:
                message = "; ".join(filter(None, [message, str(feasibility)]))
                if status in ("optimal", "feasible"):
                    status = "error"
        if bound is not None and np.isfinite(bound):
            bound = _tightened(problem, float(bound))
        else:
            bound = None
        gap = None
        if bound is not None and objective is not None:
            gap = max(abs(bound - objective), 0.0) / max(abs(objective), 1e-9)
            if gap < 1e-9:
                gap = 0.0
        trace = list(trace or [])
        if objective is not None or bound is not None:
            # The trace always ends at the reported answer (a backend may log nothing).
            final = (clock.elapsed(), objective, bound)
            if not trace or trace[-1][1:] != final[1:]:
                trace.append(final)
        return SolveResult(
            chosen=chosen_array, objective=objective, bound=bound, gap=gap, status=status,
            seconds=clock.elapsed(), trace=trace, solver=self.name,
            message=message, info=dict(info or {}),
        )


def _tightened(problem: Problem, bound: float) -> float:
    """Round a bound to the objective's lattice when the objective takes integer values only.

    FIX with integer weights, integer σ and no localization; MIN with integer costs.
    """
    if problem.sense == "fix":
        integral = (problem.localization is None and float(problem.penalty).is_integer()
                    and np.all(np.mod(problem.weights, 1) == 0))
        return float(math.floor(bound + 1e-6)) if integral else bound
    integral = bool(np.all(np.mod(problem.costs, 1) == 0))
    return float(math.ceil(bound - 1e-6)) if integral else bound


def register(cls: type[Solver]) -> type[Solver]:
    """Class decorator: make a `Solver` subclass available by its ``name``."""
    if not (isinstance(cls, type) and issubclass(cls, Solver)):
        raise TypeError("register() decorates Solver subclasses")
    if not cls.name:
        raise ValueError(f"{cls.__name__} needs a non-empty name")
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        existing = _REGISTRY[cls.name]
        if (existing.__module__, existing.__qualname__) != (cls.__module__, cls.__qualname__):
            raise ValueError(f"solver name {cls.name!r} is already registered by "
                             f"{existing.__module__}.{existing.__qualname__}")
    unknown = set(cls.status_map.values()) - set(STATUSES)
    if unknown:
        raise ValueError(f"{cls.__name__}.status_map maps to unknown statuses {sorted(unknown)}")
    _REGISTRY[cls.name] = cls
    return cls


def get_solver(name: str) -> type[Solver]:
    """The registered solver class called ``name``."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown solver {name!r}; registered solvers: "
                         f"{', '.join(sorted(_REGISTRY))}") from None
