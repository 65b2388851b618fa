"""``bip``: the exact binary integer programme solved by HiGHS through highspy.

The problem is prepared first (`camplan.solvers.prepare`: identical target rows collapsed,
dominated candidates forced out; both exact), the BIP of
`camplan.problems.formulation` is passed to HiGHS as column-wise arrays in a single call, and
the placement is evaluated on the original problem. A warm start — a given placement, the
greedy placement, or the answer of any registered heuristic run first (e.g. ``"annealing"``)
— becomes HiGHS's first incumbent, so it also prunes every node whose bound cannot beat it.
At a time limit the incumbent comes back with HiGHS's dual bound and the gap (status
"time_limit", or "interrupted" after Ctrl-C through HiGHS's interrupt callback); without an
incumbent, the repair placement (`camplan.solvers.warm_start.repair_placement`) stands in so
that a feasible answer is still returned.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from camplan.problems import Problem, formulate
from camplan.solvers import _highs
from camplan.solvers.base import Capabilities, Solver, SolveResult, stop_outcome
from camplan.solvers.prepare import prepare
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock
from camplan.solvers.warm_start import (
    check_warm_start,
    incumbent_or_repair,
    warm_start_placement,
)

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
        A placement (indices or boolean mask) to start from, or the name of another
        registered solver (e.g. "greedy", "annealing", "swap"), run first with the same seed
        and, under a time limit, a ``heuristic_share`` of it
        (`camplan.solvers.warm_start.warm_start_placement`). HiGHS uses the placement as its
        first incumbent (and so as a cutoff) when it is feasible; it helps at time limits on
        large FIX problems.
    heuristic_share:
        Fraction of the time limit a named warm-start solver may use (default 0.2).
    collapse:
        Merge identical target rows before building the model (exact; on by default).
    reduce:
        Force out dominated candidates before building the model (exact; on by default;
        `camplan.problems.reductions`).
    presolve:
        HiGHS presolve on (default) or off.
    symmetry:
        Add the Schreier–Sims ordering rows y_a ≥ y_b of the candidate symmetries
        `camplan.problems.symmetry` finds in the prepared problem (exact; off by default); a
        warm start is mapped to its image that satisfies them. HiGHS's own symmetry detection
        (``mip_detect_symmetry``) stays as ``highs_options`` set it (on by default).
    verbose:
        Print HiGHS's log.
    highs_options:
        Any further HiGHS options by name, e.g. ``{"mip_heuristic_effort": 0.3}``.
    incumbents:
        A callable polled from HiGHS's user-solution callback during the solve (for a
        portfolio whose heuristics run beside it, `camplan.solvers.auto`): a placement it
        returns (indices or a mask of the original problem; None for nothing new) is handed
        to HiGHS as an incumbent, so it becomes a cutoff mid-solve.
    stop:
        A callable polled with HiGHS's interrupt callbacks: True stops the solve as Ctrl-C
        would (for a portfolio that answered without waiting for it).
    """

    name = "bip"
    capabilities = Capabilities(exact=True, has_bound=True)
    status_map = _highs.STATUS_MAP
    requires = (("highspy", "highspy"),)

    def __init__(self, gap: float = 1e-4, threads: int | None = None,
                 warm_start: Any = None, heuristic_share: float = 0.2, collapse: bool = True,
                 reduce: bool = True, presolve: bool = True, symmetry: bool = False,
                 verbose: bool = False,
                 highs_options: dict[str, Any] | None = None,
                 incumbents: Callable[[], Any] | None = None,
                 stop: Callable[[], bool] | None = None) -> None:
        for label, hook in (("incumbents", incumbents), ("stop", stop)):
            if hook is not None and not callable(hook):
                raise ValueError(f"{label} must be None or a callable, got {hook!r}")
        if not (np.isfinite(gap) and gap >= 0):
            raise ValueError(f"gap must be a finite number >= 0, got {gap!r}")
        if threads is not None and (not isinstance(threads, int) or threads < 1):
            raise ValueError(f"threads must be None or an integer >= 1, got {threads!r}")
        if not 0 < heuristic_share < 1:
            raise ValueError(f"heuristic_share must lie in (0, 1), got {heuristic_share!r}")
        check_warm_start(warm_start, self.name)
        self.gap = float(gap)
        self.threads = threads
        self.warm_start = warm_start
        self.heuristic_share = float(heuristic_share)
        self.collapse = collapse
        self.reduce = reduce
        self.presolve = presolve
        self.symmetry = bool(symmetry)
        self.verbose = verbose
        self.highs_options = dict(highs_options or {})
        self.incumbents = incumbents
        self.stop = stop

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        import highspy

        start_placement = None
        if self.warm_start is not None:
            start_placement = warm_start_placement(problem, self.warm_start, seed, clock,
                                                   self.heuristic_share)
        reduced, lift_back = prepare(problem, self.collapse, self.reduce)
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
        symmetries = None
        if self.symmetry:
            symmetries = _add_ordering_rows(highs, reduced, formulation)
        if start_placement is not None:
            start = highspy.HighsSolution()
            reduced_start = lift_back.to_reduced(start_placement)
            if symmetries is not None:
                reduced_start = symmetries.canonical(reduced_start)
            start.col_value = formulation.start(reduced_start).tolist()
            highs.setSolution(start)
        trace = _highs.ProgressTrace(clock, self.stop)
        trace.attach(highs)
        handed = None
        if self.incumbents is not None:
            handed = _UserSolutions(problem, formulation, lift_back, self.incumbents, symmetries)
            highs.cbMipUserSolution.subscribe(handed)
        # Set last: the time spent building the model counts against the limit.
        remaining = clock.remaining()
        if remaining is not None:
            _highs.set_options(highs, {"time_limit": remaining})
        started = time.perf_counter()
        highs.run()
        run_seconds = time.perf_counter() - started

        native = _highs.model_status(highs)
        status = self.status_map.get(native, "error")
        info = highs.getInfo()
        has_solution = info.primal_solution_status == highspy.kSolutionStatusFeasible
        chosen = lift_back(formulation.placement(highs.getSolution().col_value)
                           if has_solution else None)
        status, bound = stop_outcome(status, has_solution, info.mip_dual_bound)
        chosen, message = incumbent_or_repair(problem, chosen, status, "HiGHS",
                                              start_placement)
        if status == "infeasible":
            message = "HiGHS proved the problem infeasible"
        details = {
            "native_status": native,
            **lift_back.info,
            "warm_start_objective": None if start_placement is None
            else problem.objective(start_placement),
            "model_columns": formulation.n_columns,
            "model_rows": formulation.n_rows,
            "model_nonzeros": formulation.constraints.nnz,
            "nodes": int(info.mip_node_count),
            "backend_objective": float(info.objective_function_value) if has_solution else None,
            # Wall seconds inside highs.run(); the rest of `seconds` is camplan's own work.
            "backend_seconds": run_seconds,
            "user_solutions": None if handed is None else handed.given,
            "symmetry_pairs": None if symmetries is None else len(symmetries.pairs()),
        }
        return self.finish(problem, clock, chosen, status, bound, trace.rows, message, details)


def _add_ordering_rows(highs: Any, reduced: Problem, formulation: Any) -> Any:
    """Add y_a − y_b ≥ 0 for every Schreier–Sims pair (a, b) of ``reduced``'s symmetries
    (one `addRows` call) and return the `camplan.problems.symmetry.Symmetries`."""
    import highspy

    from camplan.problems.symmetry import find_symmetries

    symmetries = find_symmetries(reduced)
    pairs = np.array(symmetries.pairs(), np.int64).reshape(-1, 2)
    if pairs.size:
        columns = np.arange(formulation.n_columns)[formulation.columns["b"]]
        count = pairs.shape[0]
        highs.addRows(count, np.zeros(count), np.full(count, highspy.kHighsInf), 2 * count,
                      np.arange(0, 2 * count, 2, dtype=np.int32),
                      columns[pairs].ravel().astype(np.int32),
                      np.tile([1.0, -1.0], count))
    return symmetries


class _UserSolutions:
    """HiGHS's user-solution callback: hands each feasible placement that ``incumbents``
    returns to HiGHS as a full column vector of the reduced model (mapped onto the
    ordering rows' side when ``symmetries`` are broken)."""

    def __init__(self, problem: Problem, formulation: Any, lift_back: Any,
                 incumbents: Callable[[], Any], symmetries: Any = None) -> None:
        self.problem, self.formulation, self.lift_back = problem, formulation, lift_back
        self.incumbents = incumbents
        self.symmetries = symmetries
        #: Placements handed to HiGHS so far.
        self.given = 0

    def __call__(self, event: Any) -> None:
        placement = self.incumbents()
        if placement is None or not self.problem.is_feasible(placement):
            return
        reduced = self.lift_back.to_reduced(placement)
        if self.symmetries is not None:
            reduced = self.symmetries.canonical(reduced)
        columns = self.formulation.start(reduced)
        event.data_in.setSolution(np.asarray(columns, dtype=np.float64))
        self.given += 1
