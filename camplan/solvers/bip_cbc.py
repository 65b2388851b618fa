"""``bip-cbc``: the same prepared BIP as ``bip``, solved by the CBC binary bundled with PuLP.

CBC runs as a subprocess: a Ctrl-C in a terminal reaches it directly (CBC stops and reports
its incumbent), but the `camplan.interrupt` flag alone does not stop it before its time limit.

The baseline solver: PuLP builds one `LpAffineExpression` per row from the CSR arrays (PuLP
needs a Python object per coefficient, so this is where camplan's modeling time goes), writes
an MPS file and runs ``pulp.PULP_CBC_CMD``. CBC's log is kept to read the proven bound, the
result line and the progress trace.
"""

from __future__ import annotations

import os
import re
import tempfile
import warnings
from typing import Any

import numpy as np

from camplan.problems import Formulation, Problem, formulate
from camplan.solvers.base import Capabilities, Solver, SolveResult
from camplan.solvers.prepare import prepare
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock
from camplan.solvers.warm_start import (
    check_warm_start,
    incumbent_or_repair,
    warm_start_placement,
)

__all__ = ["BipCbc"]

#: CBC's "Result - …" line → camplan status.
STATUS_MAP = {
    "Optimal solution found": "optimal",
    "Optimal solution found (within gap tolerance)": "optimal",
    "Stopped on time limit": "time_limit",
    "Stopped on iterations or time": "time_limit",
    "Problem proven infeasible": "infeasible",
    "Linear relaxation infeasible": "infeasible",
    "Stopped on node limit": "feasible",
    "Stopped on solutions": "feasible",
    "Stopped on ctrl-c": "feasible",
    "Linear relaxation unbounded": "error",
    "Problem proven unbounded": "error",
}

_RESULT = re.compile(r"^Result - (.+?)\s*$", re.MULTILINE)
_FINAL_BOUND = re.compile(r"^(?:Lower|Upper) bound:\s+(\S+)", re.MULTILINE)
_FOUND = re.compile(r"Cbc00(?:04|12)I Integer solution of (\S+) .*?\((\S+) seconds\)")
_PROGRESS = re.compile(
    r"Cbc0010I After \d+ nodes, \d+ on tree, (\S+) best solution, best possible (\S+) "
    r"\((\S+) seconds\)")


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if np.isfinite(value) and abs(value) < 1e49 else None


@register
class BipCbc(Solver):
    """Exact BIP with CBC (through PuLP).

    Parameters
    ----------
    gap:
        Relative gap at which CBC stops (CBC's ``ratio``); 1e-4 like ``bip``.
    threads:
        CBC threads (None: CBC's default, one).
    warm_start:
        A placement to pass as CBC's MIP start, or the name of another registered solver run
        first (as for ``bip``, with a fifth of the time limit).
    collapse:
        Merge identical target rows before building the model (exact).
    reduce:
        Force out dominated candidates before building the model (exact), as ``bip`` does.
    verbose:
        Echo CBC's log after the solve.
    """

    name = "bip-cbc"
    capabilities = Capabilities(exact=True, has_bound=True)
    status_map = STATUS_MAP
    requires = (("pulp", "pulp"),)

    def __init__(self, gap: float = 1e-4, threads: int | None = None, warm_start: Any = None,
                 collapse: bool = True, reduce: bool = True, verbose: bool = False) -> None:
        if not (np.isfinite(gap) and gap >= 0):
            raise ValueError(f"gap must be a finite number >= 0, got {gap!r}")
        if threads is not None and (not isinstance(threads, int) or threads < 1):
            raise ValueError(f"threads must be None or an integer >= 1, got {threads!r}")
        check_warm_start(warm_start, self.name)
        self.gap = float(gap)
        self.threads = threads
        self.warm_start = warm_start
        self.collapse = collapse
        self.reduce = reduce
        self.verbose = verbose

    @classmethod
    def is_available(cls) -> tuple[bool, str]:
        ok, why = super().is_available()
        if not ok:
            return ok, why
        import pulp

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            runnable = pulp.PULP_CBC_CMD(msg=False).available()
        if not runnable:
            return False, "PuLP is installed but its bundled CBC binary cannot run here"
        return True, ""

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        import pulp

        reduced, lift_back = prepare(problem, self.collapse, self.reduce)
        formulation = formulate(reduced)
        model, variables = _pulp_model(formulation)
        warm = None
        if self.warm_start is not None:
            warm = warm_start_placement(problem, self.warm_start, seed, clock)
            start = formulation.start(lift_back.to_reduced(warm))
            for variable, value in zip(variables, start.tolist(), strict=True):
                variable.setInitialValue(value)
        log, failure, offset = "", "", 0.0
        # The CBC binary has been seen to exit with an error once in a while on a busy
        # machine; one retry keeps a benchmark running, a second failure is reported.
        for _attempt in range(2):
            if clock.expired():
                failure = failure or "no time left to start CBC"
                break
            with tempfile.TemporaryDirectory(prefix="camplan-cbc-") as folder:
                log_path = os.path.join(folder, "cbc.log")
                with warnings.catch_warnings():
                    # PuLP 3.3 deprecates PULP_CBC_CMD for 4.0; it is still the bundled CBC.
                    warnings.simplefilter("ignore", DeprecationWarning)
                    command = pulp.PULP_CBC_CMD(
                        msg=False, timeLimit=clock.remaining(), gapRel=self.gap,
                        threads=self.threads, warmStart=self.warm_start is not None,
                        logPath=log_path,
                        options=[f"randomSeed {seed + 1}", f"randomCbcSeed {seed + 1}"],
                    )
                offset = clock.elapsed()
                try:
                    model.solve(command)
                    failure = ""
                except pulp.PulpSolverError as error:
                    failure = str(error)
                if os.path.exists(log_path):
                    with open(log_path) as handle:
                        log = handle.read()
            if not failure or clock.expired():
                break
        if failure:
            tail = " | ".join(log.strip().splitlines()[-3:])
            message = f"CBC failed: {failure} (log: {tail})"
            info = {"native_status": "PulpSolverError"}
            warm_status = _warm_start_status(problem, warm, clock)
            if warm_status is not None:
                return self.finish(problem, clock, warm, warm_status,
                                   message=f"{message}; its warm start is returned", info=info)
            if not clock.expired():
                return self.finish(problem, clock, None, "error", message=message, info=info)
            chosen, fallback = incumbent_or_repair(problem, None, "time_limit", "CBC")
            return self.finish(problem, clock, chosen, "time_limit",
                               message=f"{message}; {fallback}" if fallback else message,
                               info=info)
        if self.verbose:
            print(log)

        result_line = _RESULT.findall(log)
        native = result_line[-1] if result_line else pulp.LpStatus[model.status]
        status = self.status_map.get(native)
        has_solution = model.sol_status in (pulp.LpSolutionOptimal,
                                            pulp.LpSolutionIntegerFeasible)
        if status is None:  # no result line (e.g. solved in preprocessing): PuLP's own status
            status = {pulp.LpStatusOptimal: "optimal",
                      pulp.LpStatusInfeasible: "infeasible"}.get(model.status, "error")
            if status == "optimal" and model.sol_status != pulp.LpSolutionOptimal:
                status = "feasible"
        chosen = None
        if has_solution:
            values = np.array([variable.varValue or 0.0 for variable in variables])
            chosen = lift_back(formulation.placement(values))
        sign = -1.0 if formulation.maximize else 1.0  # CBC logs the minimized objective
        bound = None
        final = _FINAL_BOUND.findall(log)
        if final:
            bound = _number(final[-1])
        elif status == "optimal" and has_solution:
            bound = pulp.value(model.objective)
        trace = _trace(log, sign, offset)
        if status == "error" and chosen is None:
            # CBC stopped without a result we can read (seen when a cold start leaves it a
            # fraction of a second)
            status = _warm_start_status(problem, warm, clock) or status
        chosen, message = incumbent_or_repair(problem, chosen, status, "CBC", warm)
        if status == "infeasible":
            message = f"CBC: {native}"
        details = {
            "native_status": native,
            **lift_back.info,
            "model_columns": formulation.n_columns,
            "model_rows": formulation.n_rows,
            "backend_objective": pulp.value(model.objective) if has_solution else None,
        }
        return self.finish(problem, clock, chosen, status, bound, trace, message, details)


def _warm_start_status(problem: Problem, warm: Any, clock: Clock) -> str | None:
    """The status under which the warm start ``warm`` is returned when CBC stopped without a
    result camplan can read: a feasible answer with nothing proven about it, ``time_limit``
    once the time is up, else ``feasible``; None when there is no feasible warm start."""
    if warm is None or not problem.is_feasible(warm):
        return None
    return "time_limit" if clock.expired() else "feasible"


def _pulp_model(formulation: Formulation) -> tuple[Any, list[Any]]:
    """A PuLP problem with the formulation's columns and rows (one expression per row)."""
    import pulp

    sense = pulp.LpMaximize if formulation.maximize else pulp.LpMinimize
    model = pulp.LpProblem("camplan", sense)
    kinds = np.where(formulation.integer, pulp.LpInteger, pulp.LpContinuous)
    # PuLP >= 3.3 owns variables through the model (LpVariable() directly is deprecated).
    new_variable = getattr(model, "add_variable", pulp.LpVariable)
    variables = [
        new_variable(f"z{i}", lowBound=lower, upBound=upper, cat=kind)
        for i, (lower, upper, kind) in enumerate(zip(
            formulation.lower.tolist(), formulation.upper.tolist(), kinds.tolist(), strict=True))
    ]
    by_index = np.empty(len(variables), dtype=object)
    by_index[:] = variables
    used = np.flatnonzero(formulation.objective)
    model += pulp.LpAffineExpression(
        zip(by_index[used], formulation.objective[used].tolist(), strict=True),
        constant=formulation.offset)
    matrix = formulation.constraints
    indptr, indices, data = matrix.indptr, matrix.indices, matrix.data
    lowers, uppers = formulation.row_lower.tolist(), formulation.row_upper.tolist()
    for row in range(formulation.n_rows):
        start, end = indptr[row], indptr[row + 1]
        terms = list(zip(by_index[indices[start:end]], data[start:end].tolist(), strict=True))
        lower, upper = lowers[row], uppers[row]
        if lower == upper:
            bounds = ((pulp.LpConstraintEQ, lower),)
        else:
            bounds = tuple(item for item in ((pulp.LpConstraintGE, lower),
                                             (pulp.LpConstraintLE, upper))
                           if np.isfinite(item[1]))
        for kind, rhs in bounds:
            model.addConstraint(pulp.LpConstraint(pulp.LpAffineExpression(terms), kind,
                                                  rhs=rhs))
    return model, variables


def _trace(log: str, sign: float, offset: float) -> list[tuple[float, float | None, float | None]]:
    """(seconds, objective, bound) from CBC's integer-solution and progress lines."""
    rows: list[tuple[float, float | None, float | None]] = []
    events = []
    for match in _FOUND.finditer(log):
        events.append((match.start(), match.group(2), match.group(1), None))
    for match in _PROGRESS.finditer(log):
        events.append((match.start(), match.group(3), match.group(1), match.group(2)))
    bound = None
    for _, seconds, objective, best_possible in sorted(events):
        value = _number(objective)
        if best_possible is not None:
            bound = _number(best_possible)
        rows.append((offset + (_number(seconds) or 0.0),
                     None if value is None else sign * value,
                     None if bound is None else sign * bound))
    return rows
