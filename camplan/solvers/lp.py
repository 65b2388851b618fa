"""``lp``: the LP relaxation of the BIP, solved by HiGHS, plus a rounded feasible placement.

The relaxation's optimal value is a proven bound (FIX: upper, MIN: lower; dissertation §4.2.4,
Table 4.2). Its fractional b is rounded and repaired into a placement as described in
`camplan.solvers._repair`: forced-in candidates, the best member of every exactly-one group,
then candidates by decreasing fractional value while the packing constraints allow
(≥ 1/2, or any positive value for FIX with a camera/budget limit), then set-multicover greedy
repair until MIN's coverage and the tracking paths hold, greedy improvement for FIX, and finally
removal of redundant MIN cameras. The same is run with the threshold 1/2 and without scores
(pure greedy), and the best feasible placement is returned. The status is "optimal" when the
placement meets the bound, "feasible" otherwise.
"""

from __future__ import annotations

import numpy as np

from camplan.problems import Problem, formulate
from camplan.solvers import _highs
from camplan.solvers._repair import best_rounding
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.prepare import prepare
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock

__all__ = ["LpRelaxation"]


@register
class LpRelaxation(Solver):
    """LP relaxation bound and rounded placement (HiGHS).

    Parameters
    ----------
    collapse:
        Merge identical target rows before building the model.
    method:
        HiGHS LP method: "choose" (default), "simplex", "ipm" or "pdlp".
    verbose:
        Print HiGHS's log.
    """

    name = "lp"
    capabilities = Capabilities(has_bound=True)
    status_map = _highs.STATUS_MAP
    requires = (("highspy", "highspy"),)

    def __init__(self, collapse: bool = True, method: str = "choose",
                 verbose: bool = False) -> None:
        if method not in ("choose", "simplex", "ipm", "pdlp"):
            raise ValueError(f"method must be choose, simplex, ipm or pdlp, got {method!r}")
        self.collapse = collapse
        self.method = method
        self.verbose = verbose

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        import highspy

        reduced, lift_back = prepare(problem, self.collapse, reduce=False)
        formulation = formulate(reduced)
        highs = _highs.new_highs(self.verbose)
        _highs.load(highs, formulation, integer=False)
        _highs.ProgressTrace(clock).attach(highs, mip=False)
        _highs.set_options(highs, {"solver": self.method,
                                   "random_seed": int(seed % 2_147_483_647)})
        _highs.use_threads(highs, None)
        remaining = clock.remaining()
        if remaining is not None:
            _highs.set_options(highs, {"time_limit": remaining})
        highs.run()
        native = _highs.model_status(highs)
        lp_status = self.status_map.get(native, "error")
        info = highs.getInfo()
        details = {"native_status": native, **lift_back.info}
        if lp_status == "infeasible":
            # An infeasible relaxation proves the BIP infeasible.
            return self.finish(problem, clock, None, "infeasible",
                               message="the LP relaxation is infeasible", info=details)
        bound = None
        scores = None
        if lp_status == "optimal":
            bound = float(info.objective_function_value)
            solution = np.asarray(highs.getSolution().col_value)
            scores = solution[formulation.columns["b"]]
            details["fractional_candidates"] = int(np.sum((scores > 1e-6) & (scores < 1 - 1e-6)))
        chosen = best_rounding(problem, scores)
        if lp_status == "optimal":
            status = "feasible"
            if problem.is_feasible(chosen):
                objective = problem.objective(chosen)
                if abs(objective - bound) <= 1e-6 * max(1.0, abs(bound)):
                    status = "optimal"
        elif lp_status == "time_limit" or clock.expired():
            status = "time_limit"
        else:
            status = "feasible" if highs.getInfo().primal_solution_status == \
                highspy.kSolutionStatusFeasible else lp_status
        return self.finish(problem, clock, chosen, status, bound, info=details)
