"""The restricted-master heuristic of ``bip-benders``: the root LP's support, solved exactly.

After the root LP of the Benders master settles (cuts included), every candidate outside the
support of the LP solution ∪ the incumbent ∪ the forced-in ones is left out, and the much
smaller problem over the others (`restricted_problem`: those columns only; rows that none of
them sees collapse into one row of no coverage) is solved by ``bip-benders`` itself for a share
of the time left. Its placement is feasible for the full problem and is handed to SCIP
(``trySol``) as a new incumbent. A one-step kernel search / RINS (Angelelli, Mansini &
Speranza 2010; Danna, Rothberg & Le Pape 2005) — it runs once, at the root.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from camplan.problems import Problem
from camplan.solvers._benders_cuts import CoverageBlocks
from camplan.solvers.termination import Clock

__all__ = ["SUPPORT", "heuristic_class", "restricted_problem"]

#: A candidate is in the root LP's support when its LP value exceeds this.
SUPPORT = 1e-6

#: θ blocks of the restricted solve: its rows collapse to few (856 on the 10⁵-row hall of
#: `benchmarks/vs_chama.py`, 56 candidates), where the default of one block per 500 rows
#: gave 1 block and 66 s; 256 asked for (119 formed) proved the same optimum in 1.0 s.
BLOCKS = 256


def restricted_problem(problem: Problem, keep: np.ndarray) -> Problem:
    """``problem`` over the candidates ``keep`` only (sorted indices holding every
    forced-in candidate and one of every exactly-one group, as a feasible placement does): the
    same rows, weights and limits; the columns, costs, groups and forced sets of those
    candidates, renumbered 0 … len(keep) − 1. A placement p of it is ``keep[p]`` of the full
    problem, with the same objective. Only the features ``bip-benders`` models are carried
    (no connectivity, tracking, stereo or localization)."""
    keep = np.asarray(keep, dtype=np.int64)
    position = np.full(problem.n_candidates, -1, dtype=np.int64)
    position[keep] = np.arange(keep.size)
    if np.any(position[problem.forced_in] < 0):
        raise ValueError("the kept candidates must include every forced-in candidate")
    if np.any(problem.exactly_one[:, keep].sum(axis=1) == 0):
        raise ValueError("the kept candidates must meet every exactly-one group")
    out = position[problem.forced_out]
    geometry = {name: None if getattr(problem, name) is None else getattr(problem, name)[keep]
                for name in ("candidate_positions", "candidate_yaws")}
    return problem.replace(
        matrix=problem.matrix[:, keep], costs=problem.costs[keep],
        groups=problem.groups[:, keep], exactly_one=problem.exactly_one[:, keep],
        forced_in=position[problem.forced_in], forced_out=out[out >= 0], **geometry)


def heuristic_class():
    """The PySCIPOpt heuristic class (defined lazily: pyscipopt is imported on first use)."""
    from pyscipopt import SCIP_RESULT, Heur

    class RestrictedMaster(Heur):
        """At the root, after its LP: ``bip-benders`` on the LP support ∪ the incumbent.

        ``problem`` is the master's (reduced) problem, ``y`` / ``theta`` its variables,
        ``share`` the fraction of the time left that the restricted solve may use. ``info``
        (None until it ran): candidates kept, the restricted solve's objective, bound,
        status and seconds, and whether SCIP took its placement as a new incumbent.
        """

        def __init__(self, problem: Problem, blocks: CoverageBlocks, y: list, theta: list,
                     share: float, gap: float, seed: int, clock: Clock) -> None:
            self.problem, self.blocks, self.y, self.theta = problem, blocks, y, theta
            self.share, self.gap, self.seed, self.clock = share, gap, seed, clock
            self.info: dict[str, Any] | None = None

        def heurexec(self, heurtiming, nodeinfeasible):
            from camplan.solvers.bip_benders import BipBenders

            if self.info is not None or nodeinfeasible or not self.model.getNSols():
                return {"result": SCIP_RESULT.DIDNOTRUN}
            value = self.model.getSolVal
            best = self.model.getBestSol()
            lp = np.array([value(None, v) for v in self.y])
            incumbent = np.array([value(best, v) > 0.5 for v in self.y])
            member = (lp > SUPPORT) | incumbent
            member[self.problem.forced_in] = True
            keep = np.flatnonzero(member)
            remaining = self.clock.remaining()
            started = self.clock.elapsed()
            sub = restricted_problem(self.problem, keep)
            start = np.searchsorted(keep, np.flatnonzero(incumbent))
            result = BipBenders(blocks=BLOCKS, gap=self.gap, warm_start=start,
                                restricted_share=0.0).solve(
                sub, time_limit=None if remaining is None else self.share * remaining,
                seed=self.seed)
            self.info = {"candidates": int(keep.size), "objective": result.objective,
                         "bound": result.bound, "status": result.status,
                         "seconds": self.clock.elapsed() - started, "taken": False,
                         "found_at": _found_at(result.trace, result.objective)}
            if not result.has_placement:
                return {"result": SCIP_RESULT.DIDNOTFIND}
            mask = np.zeros(self.problem.n_candidates)
            mask[keep[result.chosen]] = 1.0
            solution = self.model.createSol(self)
            for variable, y_value in zip(self.y, mask, strict=True):
                self.model.setSolVal(solution, variable, float(y_value))
            for variable, theta_value in zip(self.theta, self.blocks.values(mask), strict=True):
                # Within SCIP's bounds on θ_B (presolve may have fixed it, e.g. a lone θ of
                # MIN with p at its lower bound): a feasible y has f_B(y) ≥ that bound, and
                # any θ_B ≤ f_B(y) satisfies the Benders constraint.
                transformed = self.model.getTransformedVar(variable)
                theta_value = min(max(theta_value, transformed.getLbGlobal()),
                                  transformed.getUbGlobal())
                self.model.setSolVal(solution, variable, float(theta_value))
            self.info["taken"] = bool(self.model.trySol(solution, free=True))
            return {"result": SCIP_RESULT.FOUNDSOL if self.info["taken"]
                    else SCIP_RESULT.DIDNOTFIND}

    return RestrictedMaster


def _found_at(trace: list, objective: float | None) -> float | None:
    """Seconds into the restricted solve at which its answer ``objective`` was first traced."""
    if objective is None:
        return None
    tolerance = 1e-6 * max(1.0, abs(objective))
    return next((float(seconds) for seconds, value, _ in trace
                 if value is not None and abs(value - objective) <= tolerance), None)
