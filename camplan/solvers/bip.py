"""``bip``: the exact binary integer programme solved by HiGHS through highspy.

The problem's identical target rows are collapsed first (`Problem.collapsed`), the BIP of
`camplan.problems.formulation` is passed to HiGHS as column-wise arrays in a single call, and
the placement is evaluated on the original problem. At a time limit the incumbent comes back
with HiGHS's dual bound and the gap (status "time_limit"); without an incumbent, a greedy
placement (`camplan.solvers._repair`) stands in so that a feasible answer is still returned.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from camplan.problems import Problem, formulate
from camplan.solvers import _highs
from camplan.solvers._repair import round_and_repair
from camplan.solvers.base import Capabilities, Clock, Solver, SolveResult, register

__all__ = ["Bip"]


@register
class Bip(Solver):
    """Exact BIP with HiGHS.

    Parameters
    ----------
    gap:
        Relative MIP gap at which HiGHS stops and reports optimal (HiGHS's own default 1e-4;
        0 proves optimality exactly). With integer weights (FIX) or costs (MIN) HiGHS also
        closes any gap smaller than one unit.
    threads:
        HiGHS worker threads (None: HiGHS decides). Changing the count between solves restarts
        HiGHS's process-wide thread pool.
    warm_start:
        A placement (indices or boolean mask) to start from, or "greedy" for the greedy
        placement of `camplan.solvers._repair`; HiGHS uses it as its first incumbent when it
        is feasible (it helps at time limits on large FIX problems).
    collapse:
        Merge identical target rows before building the model (exact; on by default).
    presolve:
        HiGHS presolve on (default) or off.
    verbose:
        Print HiGHS's log.
    highs_options:
        Any further HiGHS options by name, e.g. ``{"mip_heuristic_effort": 0.3}``.
    """

    name = "bip"
    capabilities = Capabilities(exact=True, has_bound=True, deterministic=True)
    status_map = _highs.STATUS_MAP
    requires = (("highspy", "highspy"),)

    def __init__(self, gap: float = 1e-4, threads: int | None = None,
                 warm_start: Any = None, collapse: bool = True, presolve: bool = True,
                 verbose: bool = False, highs_options: dict[str, Any] | None = None) -> None:
        if not (np.isfinite(gap) and gap >= 0):
            raise ValueError(f"gap must be a finite number >= 0, got {gap!r}")
        if threads is not None and (not isinstance(threads, int) or threads < 1):
            raise ValueError(f"threads must be None or an integer >= 1, got {threads!r}")
        self.gap = float(gap)
        self.threads = threads
        self.warm_start = warm_start
        self.collapse = collapse
        self.presolve = presolve
        self.verbose = verbose
        self.highs_options = dict(highs_options or {})

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        import highspy

        reduced = problem.collapsed()[0] if self.collapse else problem
        formulation = formulate(reduced)
        highs = _highs.new_highs(self.verbose)
        _highs.load(highs, formulation)
        _highs.set_options(highs, {
            "mip_rel_gap": self.gap,
            "random_seed": int(seed % 2_147_483_647),
            "presolve": "on" if self.presolve else "off",
            **self.highs_options,
        })
        _highs.use_threads(highs, self.threads)
        if self.warm_start is not None:
            start = highspy.HighsSolution()
            start.col_value = formulation.start(_start_placement(problem, self.warm_start)).tolist()
            highs.setSolution(start)
        trace = _highs.ProgressTrace(clock.elapsed())
        trace.attach(highs)
        # Set last: the time spent building the model counts against the limit.
        remaining = clock.remaining()
        if remaining is not None:
            _highs.set_options(highs, {"time_limit": remaining})
        highs.run()

        native = _highs.model_status(highs)
        status = self.status_map.get(native, "error")
        info = highs.getInfo()
        has_solution = info.primal_solution_status == highspy.kSolutionStatusFeasible
        chosen = formulation.placement(highs.getSolution().col_value) if has_solution else None
        bound = info.mip_dual_bound if status in ("optimal", "time_limit", "feasible") else None
        message = ""
        if chosen is None and status in ("time_limit", "feasible"):
            fallback = round_and_repair(problem)
            if problem.is_feasible(fallback):
                chosen = fallback
                message = "HiGHS had no incumbent at the time limit; greedy placement returned"
        if status == "error" and has_solution:
            status = "feasible"
        if status == "infeasible":
            message = "HiGHS proved the problem infeasible"
        details = {
            "native_status": native,
            "rows": problem.n_targets,
            "collapsed_rows": reduced.n_targets,
            "model_columns": formulation.n_columns,
            "model_rows": formulation.n_rows,
            "model_nonzeros": formulation.constraints.nnz,
            "nodes": int(info.mip_node_count),
            "backend_objective": float(info.objective_function_value) if has_solution else None,
        }
        return self.finish(problem, clock, chosen, status, bound, trace.rows, message, details)


def _start_placement(problem: Problem, warm_start: Any) -> Any:
    """The placement a ``warm_start`` option stands for."""
    if isinstance(warm_start, str):
        if warm_start != "greedy":
            raise ValueError(f"warm_start must be a placement or 'greedy', got {warm_start!r}")
        return round_and_repair(problem)
    return warm_start
