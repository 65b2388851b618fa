"""``bip-benders``: branch-and-Benders-cut for max coverage and partial set covering (k = 1).

After Cordeau, Furini & Ljubić, "Benders decomposition for very large scale partial set
covering and maximal covering location problems", EJOR 275 (2019). The master problem holds
only the candidate variables y (N) and one θ_B per block of target rows
(`camplan.solvers._benders_cuts`); the coverage variables x (M) of the compact model never
appear. θ_B ≤ f_B(y) (the weight of block B that y covers) is enforced by a SCIP constraint
handler (PySCIPOpt) that separates the closed-form Benders cut — no LP subproblem — at
fractional LP points (``conssepalp``), at integral ones (``consenfolp``), checks candidate
solutions of every heuristic (``conscheck``) and pseudo solutions (``consenfops``), and locks
θ upwards and y downwards (``conslock``) so that SCIP's presolve stays valid.

- FIX: maximize Σ_B θ_B − σ Σ y_i subject to cameras, budget, location / exactly-one groups
  and forced-in / forced-out candidates (the maximal covering location problem).
- MIN with a coverage fraction p: minimize Σ cost_i y_i subject to Σ_B θ_B ≥ p Σ ρ_j and the
  same packing constraints (the partial set covering problem).

k ≥ 2, fractional (partial-coverage) entries, MIN without p (plain set covering: every row is
its own constraint, so the compact ``bip`` is the right model) and the optional families are
not handled: `supports` says so and `solve` raises `UnsupportedProblemError`. Before the
model is built, identical rows are collapsed, dominated candidates forced out
(`camplan.problems.reductions`) and the coverage-aware presolve of
`camplan.problems.presolve` applied; the placement is evaluated on the original problem.
After the root LP, a restricted master (`camplan.solvers._benders_heuristic`: the same
model on the LP's support ∪ the incumbent) is solved for a share of the time and its
placement handed to SCIP. The bound is SCIP's dual bound; at a time limit or on Ctrl-C
(`camplan.interrupt`, through SCIP's interrupt) the incumbent comes back with its bound and
gap.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from camplan import interrupt
from camplan.problems import Problem
from camplan.problems.presolve import presolve
from camplan.problems.reductions import lift, without_dominated
from camplan.solvers._benders_cuts import CoverageBlocks, core_point
from camplan.solvers._benders_heuristic import heuristic_class
from camplan.solvers._repair import round_and_repair
from camplan.solvers.base import (
    Capabilities,
    Solver,
    SolveResult,
    UnsupportedProblemError,
    objective_is_integral,
    stop_outcome,
)
from camplan.solvers.registry import register
from camplan.solvers.termination import Clock
from camplan.solvers.warm_start import check_warm_start, warm_start_placement

__all__ = ["BipBenders"]

#: SCIP's answer does not depend on the seed beyond ties between equal optima.
RANDOMIZED = False

#: Features the master problem models; everything else is refused up front.
FEATURES = frozenset({"costs", "cameras", "budget", "coverage", "penalty", "weights", "groups",
                      "exactly_one", "forced"})

STATUS_MAP = {
    "optimal": "optimal", "gaplimit": "optimal", "timelimit": "time_limit",
    "userinterrupt": "interrupted", "nodelimit": "time_limit", "memlimit": "time_limit",
    "sollimit": "time_limit", "stallnodelimit": "time_limit", "totalnodelimit": "time_limit",
    "bestsollimit": "time_limit", "restartlimit": "time_limit", "infeasible": "infeasible",
}

#: Weight of the LP point in the in-out separation point (the rest is the core point).
STABILIZATION = 0.5

#: SCIP's LP-diving heuristics (and intshifting), switched off: see `BipBenders._solve`.
DIVING = ("actconsdiving", "adaptivediving", "coefdiving", "distributiondiving",
          "farkasdiving", "fracdiving", "guideddiving", "linesearchdiving", "pscostdiving",
          "veclendiving", "intshifting")

#: Default share of the time left at the root for the restricted-master heuristic. On the
#: ~10⁶-row hall of `benchmarks/vs_chama.py` at 600 s (189 of 1,280 candidates kept), where
#: SCIP alone keeps the swap start 7,878,679 (bound 7,989,509, gap 1.41 %): share 0.15 (85 s)
#: gave 7,931,333 at 123 s, bound 7,995,987, gap 0.82 %; 0.3 (168 s) 7,931,420 at 208 s, gap
#: 0.89 % (less time for the bound).
#: On the 10⁴ / 10⁵ halls it took 0.1 / 0.6 s; both were still proven.
RESTRICTED_SHARE = 0.15

#: Relative violation above which a cut is added (θ_B − f_B > VIOLATION · max(1, W_B)).
VIOLATION = 1e-6


def _handler_classes():
    """The PySCIPOpt plugin classes (defined lazily: pyscipopt is imported on first use)."""
    from pyscipopt import SCIP_EVENTTYPE, SCIP_RESULT, Conshdlr, Eventhdlr

    class BendersHandler(Conshdlr):
        """θ_B ≤ f_B(y) for every block, by combinatorial Benders cuts."""

        def __init__(self, blocks: CoverageBlocks, y: list, theta: list) -> None:
            self.blocks, self.y, self.theta = blocks, y, theta
            self.tolerance = VIOLATION * np.maximum(blocks.block_weight, 1.0)
            self.cuts_added = 0
            self.rounds = 0
            #: In-out stabilization (Ben-Ameur & Neto 2007) at the root: cuts are taken at a
            #: point between the LP solution and this interior "core" point.
            self.core: np.ndarray | None = None
            self._transformed: tuple[list, list] | None = None

        def _point(self, solution) -> tuple[np.ndarray, np.ndarray]:
            value = self.model.getSolVal
            y = np.clip([value(solution, v) for v in self.y], 0.0, 1.0)
            return y, np.array([value(solution, v) for v in self.theta])

        def _separate(self, force: bool) -> dict:
            if interrupt.requested():
                self.model.interruptSolve()
            y, theta = self._point(None)
            # The cut at any point, evaluated at y, is ≥ f_B(y) (it is a supporting
            # hyperplane of the concave f_B): only the blocks with θ_B > f_B(y) can have a
            # violated cut, and only their rows are read.
            open_blocks = np.flatnonzero(theta - self.blocks.values(y) > self.tolerance)
            if not open_blocks.size:
                return {"result": SCIP_RESULT.FEASIBLE if force else SCIP_RESULT.DIDNOTFIND}
            found = False
            if not force and self.core is not None and self.model.getDepth() == 0:
                point = STABILIZATION * y + (1.0 - STABILIZATION) * self.core
                self.core = point
                constants, coefficients = self.blocks.cuts(point, open_blocks)
                keep = (theta[open_blocks] - (constants + coefficients @ y)
                        > self.tolerance[open_blocks])
                found = bool(keep.any())
            if not found:
                constants, coefficients = self.blocks.cuts(y, open_blocks)
                keep = np.ones(open_blocks.size, dtype=bool)
            violated = np.flatnonzero(keep)
            if self._transformed is None:
                get = self.model.getTransformedVar
                self._transformed = ([get(v) for v in self.y], [get(v) for v in self.theta])
            y_vars, theta_vars = self._transformed
            self.rounds += 1
            cutoff = False
            for place in violated:
                block = open_blocks[place]
                row = self.model.createEmptyRowUnspec(
                    name=f"benders_{self.cuts_added}", lhs=None, rhs=float(constants[place]),
                    local=False, removable=True)
                self.model.cacheRowExtensions(row)
                self.model.addVarToRow(row, theta_vars[block], 1.0)
                start, end = coefficients.indptr[place], coefficients.indptr[place + 1]
                for column, coefficient in zip(coefficients.indices[start:end],
                                               coefficients.data[start:end], strict=True):
                    self.model.addVarToRow(row, y_vars[column], -float(coefficient))
                self.model.flushRowExtensions(row)
                self.model.addPoolCut(row)
                cutoff |= bool(self.model.addCut(row, forcecut=True))
                self.model.releaseRow(row)
                self.cuts_added += 1
            return {"result": SCIP_RESULT.CUTOFF if cutoff else SCIP_RESULT.SEPARATED}

        def conssepalp(self, constraints, nusefulconss):
            return self._separate(force=False)

        def consenfolp(self, constraints, nusefulconss, solinfeasible):
            return self._separate(force=True)

        def _holds(self, solution) -> bool:
            """θ_B ≤ f_B(y) for every block (values only: no cut is built)."""
            y, theta = self._point(solution)
            return not np.any(theta - self.blocks.values(y) > self.tolerance)

        def consenfops(self, constraints, nusefulconss, solinfeasible, objinfeasible):
            return {"result": SCIP_RESULT.FEASIBLE if self._holds(None) else SCIP_RESULT.SOLVELP}

        def conscheck(self, constraints, solution, checkintegrality, checklprows, printreason,
                      completely):
            feasible = self._holds(solution)
            return {"result": SCIP_RESULT.FEASIBLE if feasible else SCIP_RESULT.INFEASIBLE}

        def conslock(self, constraint, locktype, nlockspos, nlocksneg):
            # θ_B ≤ f_B(y), f_B increasing in y: raising θ or lowering y can violate it.
            for variable in self.theta:
                self.model.addVarLocksType(variable, locktype, nlocksneg, nlockspos)
            for variable in self.y:
                self.model.addVarLocksType(variable, locktype, nlockspos, nlocksneg)

    class ProgressHandler(Eventhdlr):
        """The trace (seconds, incumbent, bound) at every new incumbent; Ctrl-C → interrupt."""

        def __init__(self, clock: Clock) -> None:
            self.clock, self.rows = clock, []

        def eventinit(self):
            self.model.catchEvent(SCIP_EVENTTYPE.BESTSOLFOUND | SCIP_EVENTTYPE.NODESOLVED, self)

        def eventexit(self):
            self.model.dropEvent(SCIP_EVENTTYPE.BESTSOLFOUND | SCIP_EVENTTYPE.NODESOLVED, self)

        def eventexec(self, event):
            if interrupt.requested():
                self.model.interruptSolve()
            if event.getType() == SCIP_EVENTTYPE.BESTSOLFOUND:
                # The new best solution's own value: getPrimalbound still holds the previous
                # incumbent's when this event is processed.
                best = self.model.getBestSol()
                self.rows.append((self.clock.elapsed(), float(self.model.getSolObjVal(best)),
                                  float(self.model.getDualbound())))

    return BendersHandler, ProgressHandler


@register
class BipBenders(Solver):
    """Branch-and-Benders-cut with SCIP (see the module docstring).

    Parameters
    ----------
    blocks:
        Number of θ variables (target blocks; None: about one per 500 collapsed rows, between
        1 and 256). More blocks give each cut less to summarize (fewer rounds), fewer give a
        smaller master LP.
    gap:
        Relative gap at which SCIP stops and reports optimal (default 1e-4, as ``bip``).
    warm_start:
        A placement (indices or a mask) handed to SCIP as its first incumbent, the name of a
        registered solver run first for ``heuristic_share`` of the time
        (`camplan.solvers.warm_start.warm_start_placement`; default "swap": its 1-exchange
        search found 260,893 on the 10⁵-row hall in 3–5 s where greedy has 258,140, and the
        better incumbent lets SCIP fix 301 candidates by reduced cost instead of 71), or None.
    heuristic_share:
        Fraction of the time limit a named warm-start solver may use (default 0.2).
    restricted_share:
        Fraction of the time left at the root that the restricted-master heuristic may use
        (`camplan.solvers._benders_heuristic`: bip-benders on the root LP's support ∪ the
        incumbent, its placement handed to SCIP); 0 switches it off.
    presolve:
        Apply `camplan.problems.presolve` (collapsing, dominance, two-row inequalities) first.
    symmetry:
        Break the candidate symmetries `camplan.problems.symmetry` finds (orbit ordering
        constraints) — exact; off by default. A warm start is mapped to its image that
        satisfies them (`Symmetries.canonical`, as in ``bip``).
    verbose:
        Print SCIP's log.
    scip_params:
        Further SCIP parameters by name, e.g. ``{"separating/maxroundsroot": 20}``.

    ``info``: ``collapsed_rows``, ``blocks``, ``cuts``, ``separation_rounds``, ``nodes``,
    ``presolve`` (what the presolve did), ``symmetry_pairs`` (ordering rows added, None
    without ``symmetry``), ``restricted`` (the heuristic's candidates, objective, bound,
    status, seconds and whether SCIP took it; None when it did not run), ``native_status``.
    """

    name = "bip-benders"
    capabilities = Capabilities(senses=frozenset({"min", "fix"}), features=FEATURES,
                                exact=True, has_bound=True, randomized=RANDOMIZED)
    status_map = STATUS_MAP
    requires = (("pyscipopt", "pyscipopt"),)

    def __init__(self, blocks: int | None = None, gap: float = 1e-4, warm_start: Any = "swap",
                 heuristic_share: float = 0.2, restricted_share: float = RESTRICTED_SHARE,
                 presolve: bool = True, symmetry: bool = False, verbose: bool = False,
                 scip_params: dict[str, Any] | None = None) -> None:
        check_warm_start(warm_start, self.name)
        if not 0 < heuristic_share < 1:
            raise ValueError(f"heuristic_share must lie in (0, 1), got {heuristic_share!r}")
        if not 0 <= restricted_share < 1:
            raise ValueError(f"restricted_share must lie in [0, 1), got {restricted_share!r}")
        if blocks is not None and (not isinstance(blocks, int | np.integer) or blocks < 1):
            raise ValueError(f"blocks must be None or an integer >= 1, got {blocks!r}")
        if not (np.isfinite(gap) and gap >= 0):
            raise ValueError(f"gap must be a finite number >= 0, got {gap!r}")
        self.blocks = None if blocks is None else int(blocks)
        self.gap = float(gap)
        self.warm_start = warm_start
        self.heuristic_share = float(heuristic_share)
        self.restricted_share = float(restricted_share)
        self.presolve = bool(presolve)
        self.symmetry = bool(symmetry)
        self.verbose = bool(verbose)
        self.scip_params = dict(scip_params or {})

    @classmethod
    def supports(cls, problem: Problem) -> tuple[bool, str]:
        ok, why = super().supports(problem)
        if not ok:
            return ok, why
        if problem.k != 1:
            return False, (f"solver {cls.name!r} solves k = 1 only (for k >= 2 the Benders "
                           "subproblem is not integral); use 'bip'")
        if problem.sense == "min" and problem.coverage is None:
            return False, (f"solver {cls.name!r} solves MIN with a coverage fraction p "
                           "(partial set covering); plain set covering is 'bip'")
        return True, ""

    def _solve(self, problem: Problem, time_limit: float | None, seed: int,
               clock: Clock) -> SolveResult:
        import pyscipopt
        from pyscipopt import SCIP_HEURTIMING

        if self.presolve:
            reduced, report = presolve(problem)
            dominator = report.dominator
        else:
            reduced, _ = problem.collapsed()
            reduced, dominator = without_dominated(reduced)
            report = None
        keep = np.flatnonzero(reduced.weights > 0)
        if keep.size < reduced.n_targets:
            reduced = reduced.select_targets(keep)
        if reduced.n_targets == 0:
            raise UnsupportedProblemError(f"solver {self.name!r}: no target row has a weight")
        n_blocks = self.blocks or int(np.clip(reduced.n_targets // 500, 1, 256))
        blocks = CoverageBlocks(reduced.matrix, reduced.weights, n_blocks)
        model = pyscipopt.Model("camplan-benders")
        if not self.verbose:
            model.hideOutput()
        n = reduced.n_candidates
        lower = np.zeros(n)
        lower[reduced.forced_in] = 1.0
        upper = np.ones(n)
        upper[reduced.forced_out] = 0.0
        fix = reduced.sense == "fix"
        y = [model.addVar(f"y{i}", vtype="B", lb=lower[i], ub=upper[i],
                          obj=-reduced.penalty if fix else float(reduced.costs[i]))
             for i in range(n)]
        theta = [model.addVar(f"theta{b}", vtype="C", lb=0.0, ub=float(blocks.block_weight[b]),
                              obj=1.0 if fix else 0.0) for b in range(blocks.n_blocks)]
        model.setMaximize() if fix else model.setMinimize()
        _packing(model, reduced, y)
        if not fix:
            total = float(problem.weights.sum())
            model.addCons(pyscipopt.quicksum(theta) >= reduced.coverage * total - 1e-9 * total,
                          name="fraction")
        start_placement = None
        if self.warm_start is not None:
            given = warm_start_placement(problem, self.warm_start, seed, clock,
                                         self.heuristic_share)
            start_placement = lift(np.flatnonzero(problem.mask(given)), dominator)
            if not reduced.is_feasible(start_placement):
                start_placement = None
        symmetries = None
        if self.symmetry:
            from camplan.problems.symmetry import find_symmetries

            symmetries = find_symmetries(reduced)
            if start_placement is not None:
                # The start must satisfy the ordering rows below, or SCIP drops it: its image
                # under the symmetries does, with the same value (as `bip` hands HiGHS).
                start_placement = symmetries.canonical(start_placement)
        # The first master LP holds the cuts at y = 0 (the aggregated linking rows), at the
        # in-out core point and at the warm start, so that the root does not begin from a
        # bound of Σ W_B.
        points = [np.zeros(n), core_point(reduced)]
        if start_placement is not None:
            points.append(reduced.mask(start_placement).astype(np.float64))
        for index, point in enumerate(points):
            constants, cuts = blocks.cuts(point)
            for b in range(blocks.n_blocks):
                start, end = cuts.indptr[b], cuts.indptr[b + 1]
                model.addCons(theta[b] <= float(constants[b]) + pyscipopt.quicksum(
                    float(c) * y[i] for i, c in zip(cuts.indices[start:end],
                                                    cuts.data[start:end], strict=True)),
                    name=f"initial{index}_{b}")
        if symmetries is not None:
            for first, second in symmetries.pairs():
                model.addCons(y[first] >= y[second], name=f"orbit_{first}_{second}")
        handler_class, progress_class = _handler_classes()
        handler = handler_class(blocks, y, theta)
        handler.core = core_point(reduced)
        # Cuts at the fractional LP point of every node (sepafreq 1), not only the root: on the
        # ~10⁶-row hall, root-only separation ran 378 nodes in 600 s and moved the bound from
        # the root's 8,028,625 to 8,026,417; separating everywhere, 69 nodes reached 7,993,214.
        model.includeConshdlr(handler, "camplan_benders", "combinatorial Benders cuts",
                              sepapriority=1_000_000, enfopriority=-1_000_000,
                              chckpriority=-1_000_000, sepafreq=1, propfreq=-1, eagerfreq=-1,
                              needscons=True)
        constraint = model.createCons(handler, "coverage", initial=True, separate=True,
                                      enforce=True, check=True, propagate=False,
                                      removable=False)
        model.addPyCons(constraint)
        restricted = None
        if self.restricted_share > 0:
            restricted = heuristic_class()(reduced, blocks, y, theta, self.restricted_share,
                                           self.gap, seed, clock)
            model.includeHeur(restricted, "camplan_restricted", "restricted master", "R",
                              priority=-1_000_000, freq=0, maxdepth=0,
                              timingmask=SCIP_HEURTIMING.AFTERLPNODE, usessubscip=True)
        progress = progress_class(clock)
        model.includeEventhdlr(progress, "camplan_progress", "trace and Ctrl-C")
        if fix and objective_is_integral(reduced):
            # Every solution with θ_B = f_B(y) (and an optimal one has it) has an integral
            # objective; SCIP then rounds its dual bound, so a bound below incumbent + 1 is a
            # proof (θ is continuous, so SCIP cannot see this itself).
            model.setObjIntegral()
        model.setParam("limits/gap", self.gap)
        model.setParam("randomization/randomseedshift", int(seed % 2_147_483_647))
        model.setParam("display/verblevel", 4 if self.verbose else 0)
        # The cmir aggregation separator spends most of the root on the dense Benders rows
        # and finds little there; the Benders cuts themselves are forced past the cut
        # selector (they are nearly parallel, and each one closes a block's own gap).
        model.setParam("separating/aggregation/freq", -1)
        # The warm start is the incumbent; RENS, the feasibility pump and conflict diving
        # re-solve the master LP (dense Benders rows) many times for little: on the 10⁵-row
        # hall of `benchmarks/vs_chama.py` they found nothing, and without them SCIP proved
        # the optimum (`results/vs_chama.md`) where it had stopped at 120 s with a 1 % gap.
        for heuristic in ("rens", "feaspump", "conflictdiving"):
            model.setParam(f"heuristics/{heuristic}/freq", -1)
        # The diving heuristics and intshifting re-solve the master LP along a dive: on the
        # ~10⁶-row hall they took 92 of 600 s (adaptive 29, pscost 24, distribution 17,
        # frac 14, intshifting 8) and found nothing; on the 10⁵-row hall every improvement
        # came from node LP solutions and strong branching, none from them.
        for heuristic in DIVING:
            if _has_param(model, f"heuristics/{heuristic}/freq"):
                model.setParam(f"heuristics/{heuristic}/freq", -1)
        # Strong branching on the dense master LP took 168 of those 600 s for 11 nodes;
        # pseudo-costs count as reliable after one strong-branching observation.
        model.setParam("branching/relpscost/maxreliable", 1.0)
        for key, value in self.scip_params.items():
            model.setParam(key, value)
        if start_placement is not None:
            solution = model.createSol()
            mask = reduced.mask(start_placement).astype(np.float64)
            for i in range(n):
                model.setSolVal(solution, y[i], mask[i])
            for b, value in enumerate(blocks.values(mask)):
                model.setSolVal(solution, theta[b], float(value))
            model.addSol(solution, free=True)
        remaining = clock.remaining()
        if remaining is not None:
            model.setParam("limits/time", remaining)
        failure = ""
        try:
            model.optimize()
        except Exception as error:  # PySCIPOpt raises a bare Exception for a SCIP error
            # e.g. "unresolved numerical troubles in LP" deep in the tree (seen on the ~10⁶-row
            # hall with separating/maxrounds 1): the incumbent and the bound of the nodes
            # solved so far are still SCIP's, so they are returned (`stop_outcome`).
            failure = f"SCIP stopped with an error: {error}"
        if self.verbose:
            model.printStatistics()

        native = "error" if failure else model.getStatus()
        chosen = None
        if model.getNSols():
            best = model.getBestSol()
            chosen = np.flatnonzero([model.getSolVal(best, v) > 0.5 for v in y])
        status, bound = stop_outcome(self.status_map.get(native, "error"), chosen is not None,
                                     float(model.getDualbound()))
        if bound is not None and (not np.isfinite(bound) or model.isInfinity(abs(bound))):
            bound = None
        message = failure
        if chosen is None and status in ("time_limit", "interrupted"):
            fallback = start_placement if start_placement is not None \
                else round_and_repair(problem)
            if problem.is_feasible(fallback):
                chosen = fallback
                message = ("SCIP had no incumbent at the time limit; its warm start returned"
                           if start_placement is not None else
                           "SCIP had no incumbent at the time limit; greedy placement returned")
        if native == "userinterrupt":
            message = "stopped on request (Ctrl-C)" if interrupt.requested() else native
        if status == "infeasible":
            message = "SCIP proved the problem infeasible"
        info = {
            "native_status": native, "rows": problem.n_targets,
            "collapsed_rows": reduced.n_targets, "blocks": blocks.n_blocks,
            "cuts": handler.cuts_added, "separation_rounds": handler.rounds,
            "nodes": int(model.getNNodes()),
            "dominated_candidates": int(np.count_nonzero(dominator != -1)),
            "warm_start_objective": None if start_placement is None
            else problem.objective(start_placement),
            "presolve": "off" if report is None else report.summary(),
            "symmetry_pairs": None if symmetries is None else len(symmetries.pairs()),
            "restricted": None if restricted is None else restricted.info,
        }
        return self.finish(problem, clock, chosen, status, bound, progress.rows, message, info)


def _has_param(model, name: str) -> bool:
    """Whether this SCIP has the parameter ``name`` (heuristics differ between versions)."""
    try:
        model.getParam(name)
    except KeyError:
        return False
    return True


def _packing(model, problem: Problem, y: list) -> None:
    """Cameras, budget, location and exactly-one groups as linear constraints on y."""
    from pyscipopt import quicksum

    if problem.cameras is not None:
        model.addCons(quicksum(y) <= problem.cameras, name="cameras")
    if problem.budget is not None:
        model.addCons(quicksum(float(c) * v for c, v in zip(problem.costs, y, strict=True))
                      <= problem.budget + 1e-9, name="budget")
    for name, matrix, exact in (("group", problem.groups, False),
                                ("exactly_one", problem.exactly_one, True)):
        for g in range(matrix.shape[0]):
            members = quicksum(y[i] for i in matrix.indices[matrix.indptr[g]:matrix.indptr[g + 1]])
            model.addCons(members == 1 if exact else members <= 1, name=f"{name}{g}")
