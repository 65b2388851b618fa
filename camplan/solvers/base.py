"""The solver interface: `Solver`, `Capabilities`, `SolveResult` and the registry.

A solver is a `Solver` subclass with a ``name``, declared ``capabilities``, a ``status_map``
from its backend's native statuses to camplan's `STATUSES`, the optional packages it
``requires`` (checked without importing them), configuration in ``__init__`` (scikit-learn
style), an optional `Solver.prepare` and a ``_solve`` method. Decorate it with
`camplan.solvers.registry.register` inside any module of `camplan.solvers` and it is found by
name (docs/design.md, "Solvers"):

    @register
    class Greedy(Solver):
        name = "greedy"
        capabilities = Capabilities(has_bound=True, bound_always=False)

        def _solve(self, problem, time_limit, seed, clock):
            chosen = ...           # call clock.expired() between chunks of work
            return self.finish(problem, clock, chosen, status="feasible")
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from camplan.problems import Problem
from camplan.solvers.termination import Clock, Progress

__all__ = [
    "STATUSES",
    "STOPPED",
    "Capabilities",
    "Clock",
    "SolveResult",
    "Solver",
    "SolverUnavailableError",
    "UnsupportedProblemError",
    "relative_gap",
    "stop_outcome",
]

#: The statuses every solver reports (the backend's own status is kept in ``info``):
#: "time_limit" and "interrupted" (Ctrl-C, `camplan.interrupt`) keep the incumbent, the bound
#: and the gap found so far.
STATUSES = ("optimal", "feasible", "time_limit", "interrupted", "infeasible", "error")

#: Statuses of a solve cut short by a stopping rule.
STOPPED = ("time_limit", "interrupted")

#: Slack, in objective units (relative above 1), of the bound rules: a bound within it of an
#: integer is rounded to that integer on an integer-valued objective, and a bound is
#: contradicted by the placement only when it is more than this on the wrong side of its value.
BOUND_TOLERANCE = 1e-6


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
    """What a solver handles and promises; the defaults are the common case, so a solver
    states only what is special about it (scikit-learn ``_tags`` style).

    ``senses``: subset of {"min", "fix"}; ``features``: the `Problem.FEATURES` it handles;
    ``exact``: returns an optimum (up to its relative ``gap`` option) when it finishes;
    ``has_bound``: reports a proven bound whenever it returns "optimal", "feasible" or a
    stopped status with a placement, on every problem it supports (``bound_always=False``:
    only on some problems, e.g. greedy's approximation guarantee); ``randomized``: the answer
    depends on the seed (so repeating it with other seeds says something; the same seed
    always gives the same answer, for every solver).
    """

    senses: frozenset[str] = frozenset({"min", "fix"})
    features: frozenset[str] = Problem.FEATURES
    exact: bool = False
    has_bound: bool = False
    bound_always: bool = True
    randomized: bool = False


class Solver:
    """Base class of every solver; see the module docstring for how to add one.

    Subclass contract: class attributes ``name``, ``capabilities``, ``requires`` (and
    ``status_map`` for a backend's native statuses); configuration in ``__init__``;
    `prepare` (optional, run before the clock starts: compile kernels, import a backend);
    ``_solve(problem, time_limit, seed, clock)`` returning `finish`'s result. Long loops call
    ``clock.expired()`` between chunks and, when it is true, return their incumbent with
    ``status=clock.stop_status()``.
    """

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
        """(True, "") when the solver can run here, else (False, why and how to fix it).

        A module that is not installed is found without importing anything; an installed one
        is imported once, which also catches a broken binary wheel.
        """
        for module, package in cls.requires:
            hint = f"solver {cls.name!r} needs the optional package {package!r} " \
                   f"(pip install {package})"
            try:
                if importlib.util.find_spec(module) is None:
                    return False, f"{hint}: no module named {module!r}"
                importlib.import_module(module)
            except Exception as error:  # ImportError, or a broken binary wheel
                return False, f"{hint}: {error}"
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

    def prepare(self) -> None:
        """Work done once before the clock starts (compiling kernels); no-op by default."""

    def solve(self, problem: Problem, time_limit: float | None = None, seed: int = 0,
              progress: Progress | None = None) -> SolveResult:
        """Solve ``problem``; the result is also kept in ``self.result_``.

        ``progress(seconds, objective, bound)`` is called when the incumbent or the bound
        changes and about once a second (`camplan.solvers.termination`). A stop requested
        through `camplan.interrupt` ends the solve within about a second with status
        "interrupted" and the incumbent.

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
        if progress is not None and not callable(progress):
            raise TypeError(f"progress must be a callable (seconds, objective, bound), "
                            f"got {type(progress).__name__}")
        ok, why = self.is_available()
        if not ok:
            raise SolverUnavailableError(why)
        ok, why = self.supports(problem)
        if not ok:
            raise UnsupportedProblemError(why)
        problem.check_reachable()
        self.prepare()
        clock = Clock(time_limit, progress)
        clock.expired()  # a stop requested before the solve began is seen by every solver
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
        optimal/feasible it becomes "error", with a stopped status it is reported without
        objective. A bound the placement contradicts (`_contradicted`) is dropped, and
        "optimal" becomes "feasible". A "time_limit" or "feasible" status of a solve that the
        clock saw interrupted becomes "interrupted".
        """
        if status not in STATUSES:
            raise ValueError(f"unknown status {status!r}")
        if clock.interrupted and status in ("time_limit", "feasible"):
            status = "interrupted"
            message = message or "stopped on request (Ctrl-C); the incumbent is returned"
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
        if _contradicted(problem, bound, objective):
            # a feasible placement beats the "bound": the backend's proof is wrong (seen from
            # HiGHS on a 668,694-row FIX instance near a 10 GiB memory cap), so nothing is claimed
            message = "; ".join(filter(None, [
                message, f"the backend's bound {bound:.10g} is on the wrong side of the "
                f"placement's value {objective:.10g}: no bound is reported"]))
            bound = None
            if status == "optimal":
                status = "feasible"
        gap = relative_gap(bound, objective)
        trace = list(trace or [])
        if objective is not None or bound is not None:
            # The trace always ends at the reported answer (a backend may log nothing).
            final = (clock.elapsed(), objective, bound)
            if not trace or tuple(trace[-1][1:]) != final[1:]:
                trace.append(final)
            clock.report(objective, bound)
        return SolveResult(
            chosen=chosen_array, objective=objective, bound=bound, gap=gap, status=status,
            seconds=clock.elapsed(), trace=trace, solver=self.name,
            message=message, info=dict(info or {}),
        )


def stop_outcome(status: str, has_solution: bool, dual_bound: float | None
                 ) -> tuple[str, float | None]:
    """(status, bound) of an exact backend's stop: ``status`` as its ``status_map`` names it,
    whether the backend holds a feasible solution, and its dual bound. An "error" stop that
    still holds a solution (HiGHS near a memory cap, SCIP's "error in LP solver") is
    "feasible" — decided first, so that it keeps the dual bound like every other stop with an
    incumbent; `Solver.finish` then drops a bound the placement beats."""
    if status == "error" and has_solution:
        status = "feasible"
    kept = status in ("optimal", "time_limit", "feasible", "interrupted")
    return status, dual_bound if kept else None


def relative_gap(bound: float | None, objective: float | None) -> float | None:
    """|bound − objective| / |objective| (0 below 1e-9; None without both) — the one gap rule."""
    if bound is None or objective is None:
        return None
    gap = max(abs(bound - objective), 0.0) / max(abs(objective), 1e-9)
    return 0.0 if gap < 1e-9 else gap


def objective_is_integral(problem: Problem) -> bool:
    """Whether every placement's objective is an integer: FIX with integer weights, integer σ
    and no localization; MIN with integer costs."""
    if problem.sense == "fix":
        return bool(problem.localization is None and float(problem.penalty).is_integer()
                    and np.all(np.mod(problem.weights, 1) == 0))
    return bool(np.all(np.mod(problem.costs, 1) == 0))


def _tightened(problem: Problem, bound: float) -> float:
    """Round a bound to the objective's lattice when the objective takes integer values only
    (`objective_is_integral`)."""
    if not objective_is_integral(problem):
        return bound
    if problem.sense == "fix":
        return float(math.floor(bound + BOUND_TOLERANCE))
    return float(math.ceil(bound - BOUND_TOLERANCE))


def _contradicted(problem: Problem, bound: float | None, objective: float | None) -> bool:
    """True when a feasible placement's ``objective`` is beyond the claimed ``bound`` (above it
    for FIX, below it for MIN) by more than :data:`BOUND_TOLERANCE` (relative above 1)."""
    if bound is None or objective is None:
        return False
    slack = BOUND_TOLERANCE * max(1.0, abs(objective))
    return objective > bound + slack if problem.sense == "fix" else objective < bound - slack
