"""Proven bounds on a problem's optimum, and attaching the best one to any solver's result.

    bound(problem, method="lp")            # LP relaxation (HiGHS): fast, the weakest
    bound(problem, method="sdp", lift="cameras")   # Lovász–Schrijver N+ (`camplan.solvers.sdp`)
    attach_bound(result, problem, "sdp")   # a heuristic's result gets the bound and its gap

A bound is an upper bound on the optimum for FIX (maximize) and a lower bound for MIN. Both
methods are relaxations of the problem's BIP, so ``lp ≥ sdp ≥ optimum`` for FIX (reversed for
MIN), up to the solvers' tolerances; the SDP value reported is the safe dual bound of
`camplan.solvers.sdp`, valid at any SCS accuracy. With ``tighten=True`` (default) the bound
is rounded to the objective's lattice when the objective only takes integer values (integer
weights and σ for FIX, integer costs for MIN), like every solver's ``result.bound``.

These are the building blocks of the package-level ``camplan.bound(problem, method)`` and of
the ``bound=`` option of ``camplan.solvers.solve`` (exposed by the package maintainer, not
here): ``solve(problem, "annealing", bound="sdp")`` is ``attach_bound(solve(problem,
"annealing"), problem, "sdp")``.
"""

from __future__ import annotations

import math
import time
from typing import Any

from camplan.problems import Problem, formulate
from camplan.solvers.base import SolveResult, UnsupportedProblemError, _tightened

__all__ = ["METHODS", "attach_bound", "bound"]

#: The bounding methods.
METHODS = ("lp", "sdp")


def bound(problem: Problem, method: str = "lp", *, tighten: bool = True,
          time_limit: float | None = None, **options: Any) -> float:
    """A proven bound on the optimum of ``problem`` (FIX: upper, MIN: lower).

    ``method``: "lp" (the LP relaxation solved by HiGHS; option ``collapse``) or "sdp" (the
    lifted SDP; options of `camplan.solvers.sdp.sdp_bound`: ``backend``, ``lift``,
    ``products``, ``memory_limit``, ``eps``, ``max_iters``, ``collapse``). ``tighten``: round
    to the objective's integer lattice when it has one. Returns −inf (FIX) / +inf (MIN) when
    the relaxation proves the problem infeasible. Raises `camplan.solvers.sdp.SdpTooLargeError`
    when the SDP would not fit in ``memory_limit``, and RuntimeError when the backend ends
    without a bound (e.g. a time limit before the LP's optimum).
    """
    value, _ = _bound(problem, method, time_limit, options)
    if value is None:
        raise RuntimeError(f"the {method} relaxation ended without a bound "
                           f"(time_limit={time_limit!r})")
    if tighten and math.isfinite(value):
        value = _tightened(problem, value)
    return value


def _bound(problem: Problem, method: str, time_limit: float | None,
           options: dict[str, Any]) -> tuple[float | None, dict[str, Any]]:
    if method == "lp":
        unknown = set(options) - {"collapse"}
        if unknown:
            raise TypeError(f"bound(method='lp') got unknown options {sorted(unknown)}")
        return _lp_bound(problem, time_limit, **options)
    if method == "sdp":
        from camplan.solvers.sdp import sdp_bound

        return sdp_bound(problem, time_limit=time_limit, **options)
    raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}, got {method!r}")


def _lp_bound(problem: Problem, time_limit: float | None,
              collapse: bool = True) -> tuple[float | None, dict[str, Any]]:
    """The LP relaxation's optimal value (HiGHS), not rounded."""
    from camplan.solvers import _highs
    from camplan.solvers.prepare import prepare

    reduced, _ = prepare(problem, collapse, reduce=False)
    formulation = formulate(reduced)
    highs = _highs.new_highs(False)
    _highs.load(highs, formulation, integer=False)
    if time_limit is not None:
        _highs.set_options(highs, {"time_limit": max(float(time_limit), 0.01)})
    highs.run()
    native = _highs.model_status(highs)
    info: dict[str, Any] = {"native_status": native, "collapsed_rows": reduced.n_targets}
    if native in ("kInfeasible", "kUnboundedOrInfeasible"):
        return (-math.inf if problem.sense == "fix" else math.inf), info
    if native != "kOptimal":
        return None, info
    return float(highs.getInfo().objective_function_value), info


def attach_bound(result: SolveResult, problem: Problem, method: str = "lp", *,
                 time_limit: float | None = None, **options: Any) -> SolveResult:
    """Give ``result`` the best bound available: its own or ``method``'s, whichever is tighter.

    Updates ``result`` in place (and returns it): ``bound``, ``gap`` (|bound − objective| /
    |objective|, as every solver reports it), the status "optimal" when a feasible result now
    meets its bound, a final trace row, and ``info["bound_method"]`` (who supplied the bound),
    ``info["bound_seconds"]`` and ``info["<method>_bound"]`` (the raw value). When the SDP is
    refused for memory (`SdpTooLargeError`) or ends without a bound, the result keeps its own
    bound and the reason is appended to ``message`` and kept in ``info["bound_message"]`` (the
same for a problem feature the SDP does not support).
    """
    started = time.perf_counter()
    try:
        raw, _ = _bound(problem, method, time_limit, options)
    except UnsupportedProblemError as error:  # SdpTooLargeError, or a feature sdp lacks
        raw = None
        note = str(error)
    else:
        note = "" if raw is not None else f"the {method} relaxation ended without a bound"
    result.info["bound_seconds"] = time.perf_counter() - started
    result.info[f"{method}_bound"] = raw
    if note:
        result.info["bound_message"] = note
        result.message = "; ".join(filter(None, [result.message, note]))
        return result
    if not math.isfinite(raw):
        # The relaxation proves infeasibility; a result with a placement contradicts it.
        result.info["bound_message"] = f"the {method} relaxation is infeasible"
        if result.objective is None and result.status in ("feasible", "time_limit", "error"):
            result.status = "infeasible"
        return result
    value = _tightened(problem, raw)
    fix = problem.sense == "fix"
    current = result.bound
    if current is None or (value < current if fix else value > current):
        result.bound = value
        result.info["bound_method"] = method
    else:
        result.info.setdefault("bound_method", result.solver or "solver")
    if result.objective is not None:
        gap = max(abs(result.bound - result.objective), 0.0) / max(abs(result.objective), 1e-9)
        result.gap = 0.0 if gap < 1e-9 else gap
        if result.gap == 0.0 and result.status in ("feasible", "time_limit"):
            result.status = "optimal"
    final = (result.seconds, result.objective, result.bound)
    if not result.trace or tuple(result.trace[-1][1:]) != final[1:]:
        result.trace.append(final)
    return result
