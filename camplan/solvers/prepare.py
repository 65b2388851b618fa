"""The one preparation step of every model-based solver and bound: `prepare`.

    reduced, lift_back = prepare(problem, collapse=True, reduce=True)
    ...                                 # build and solve a model of ``reduced``
    chosen = lift_back(chosen_on_reduced)

Both steps are exact (docs/design.md, "Formulations"): ``collapse`` merges identical target rows
(`Problem.collapsed`), ``reduce`` forces out dominated candidates
(`camplan.problems.reductions`). Candidates keep their indices, so a placement of the reduced
problem is a placement of the original; `LiftBack` maps it back (and checks its indices) and
maps a warm start the other way (`LiftBack.to_reduced`: dominated candidates replaced by their
dominators).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from camplan.problems import Problem
from camplan.problems.reductions import lift, without_dominated

__all__ = ["LiftBack", "Prepared", "prepare"]


class LiftBack:
    """Maps placements between the original problem and its prepared form.

    ``rows``: (M,) the reduced row of every original row; ``dominator``: (N,) the dominating
    candidate of every dominated one (−1: not dominated); ``info``: rows before/after
    collapsing and the number of dominated candidates (for ``SolveResult.info``).
    """

    def __init__(self, original: Problem, rows: np.ndarray, dominator: np.ndarray) -> None:
        self.original = original
        self.rows = rows
        self.dominator = dominator
        self.info: dict[str, Any] = {
            "rows": original.n_targets,
            "collapsed_rows": int(rows.max(initial=-1)) + 1,
            "dominated_candidates": int(np.count_nonzero(dominator != -1)),
        }

    def __call__(self, placement: Any) -> np.ndarray | None:
        """The reduced problem's placement (indices or mask) on the original; None stays None."""
        if placement is None:
            return None
        return np.flatnonzero(self.original.mask(placement)).astype(np.int64)

    def to_reduced(self, placement: Any) -> np.ndarray | None:
        """A placement of the original (e.g. a warm start) made valid on the reduced problem:
        dominated candidates replaced by their dominators, so it stays feasible and does not
        get worse."""
        if placement is None:
            return None
        indices = np.flatnonzero(self.original.mask(placement))
        if not np.any(self.dominator != -1):
            return indices.astype(np.int64)
        return lift(indices, self.dominator)


class Prepared(NamedTuple):
    """(reduced problem, `LiftBack`)."""

    problem: Problem
    lift_back: LiftBack


def prepare(problem: Problem, collapse: bool = True, reduce: bool = True) -> Prepared:
    """The problem a model is built from: identical rows merged (``collapse``) and dominated
    candidates forced out (``reduce``), both exact; see the module docstring."""
    reduced, rows = problem.collapsed() if collapse else (problem, np.arange(problem.n_targets))
    dominator = np.full(problem.n_candidates, -1, np.int64)
    if reduce:
        reduced, dominator = without_dominated(reduced)
    return Prepared(reduced, LiftBack(problem, rows, dominator))
