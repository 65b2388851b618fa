"""Which target samples any placement can reach: `max_coverage`, `check_reachable`.

A MIN problem that asks for a sample no choice of candidates can see k times is infeasible
before any solve; `check_reachable` says so (`UnreachableSamplesError`, naming the samples and
`Problem.drop_unreachable`), and every solver calls it first.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from camplan.problems._checks import UnreachableSamplesError, few

if TYPE_CHECKING:
    from camplan.problems.problem import Problem

__all__ = ["check_reachable", "max_coverage"]


def max_coverage(problem: Problem) -> np.ndarray:
    """(M,) an upper bound on how often each sample can be seen by any feasible placement.

    Each location or exactly-one group contributes at most its best entry in the row
    (a candidate in several groups counts in the first); forced-out candidates count zero.
    With stereo, the number of allowed pairs seeing the sample.
    """
    if problem.stereo is not None:
        return np.asarray(problem.stereo_pairs[1].sum(axis=1)).ravel()
    allowed = np.ones(problem.n_candidates, bool)
    allowed[problem.forced_out] = False
    if not (problem.groups.shape[0] or problem.exactly_one.shape[0]):
        return problem.matrix @ allowed.astype(np.float64)
    membership = sp.vstack([problem.groups, problem.exactly_one]).tocsc()
    label = np.full(problem.n_candidates, -1, np.int64)
    if membership.shape[0]:
        has_group = np.diff(membership.indptr) > 0
        first_group = membership.indices[membership.indptr[:-1][has_group]]
        label[has_group] = first_group
    if not problem.features & {"fractional"}:
        # 0/1 entries: a group's best entry is min(1, its row sum) — two sparse products.
        grouped = (label >= 0) & allowed
        assignment = sp.csr_matrix(
            (np.ones(int(grouped.sum())), (np.flatnonzero(grouped), label[grouped])),
            shape=(problem.n_candidates, membership.shape[0]))
        per_group = (problem.matrix @ assignment).tocsr()
        np.minimum(per_group.data, 1.0, out=per_group.data)
        alone = ((label < 0) & allowed).astype(np.float64)
        return np.asarray(per_group.sum(axis=1)).ravel() + problem.matrix @ alone
    # Ungrouped candidates get a label of their own.
    alone = label < 0
    label[alone] = membership.shape[0] + np.flatnonzero(alone)
    coo = problem.matrix[:, allowed].tocoo()
    columns = np.flatnonzero(allowed)[coo.col]
    n_labels = membership.shape[0] + problem.n_candidates
    keys = coo.row.astype(np.int64) * n_labels + label[columns]
    order = np.argsort(keys, kind="stable")
    keys, values = keys[order], coo.data[order]
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if keys.size else keys
    best = np.maximum.reduceat(values, starts) if keys.size else values
    return np.bincount(keys[starts] // n_labels, weights=best, minlength=problem.n_targets)

def check_reachable(problem: Problem) -> None:
    """Raise `UnreachableSamplesError` when a MIN problem asks the impossible.

    Every sample must be reachable (coverage None), or the reachable weight must reach
    p Σ ρ. The message names the samples and `Problem.drop_unreachable`.
    """
    if problem.sense != "min":
        return
    rows = problem.unreachable()
    if not rows.size:
        return
    where = ""
    positions = None if problem.target_positions is None else problem.target_positions[rows]
    if positions is not None:
        shown = "; ".join(f"({x:.2f}, {y:.2f}, {z:.2f})" for x, y, z in positions[:5])
        where = f" at {shown}{' …' if rows.size > 5 else ''}"
    if problem.coverage is None:
        message = (f"MIN problem is infeasible: {rows.size} of {problem.n_targets} target samples "
                   f"cannot be seen {problem.k} times by any choice of candidates (sample ids "
                   f"{few(problem.target_ids[rows])}{where}). Call problem.drop_unreachable() to "
                   f"drop them explicitly, or add candidates that see them.")
    else:
        total = problem.weights.sum()
        reachable = (total - problem.weights[rows].sum()) / total if total else 1.0
        if reachable >= problem.coverage - 1e-9:
            return
        message = (f"MIN problem is infeasible: even all candidates cover at most "
                   f"{reachable:.4%} of the sample weight, below p = {problem.coverage:.4%}; "
                   f"{rows.size} samples are unreachable (sample ids "
                   f"{few(problem.target_ids[rows])}{where}). Call problem.drop_unreachable() "
                   f"to drop them explicitly.")
    raise UnreachableSamplesError(message, rows, problem.target_ids[rows], positions)
