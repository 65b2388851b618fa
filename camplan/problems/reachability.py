"""Which target samples any placement can reach: `max_coverage`, `check_reachable`.

Both work on an in-memory matrix and on an out-of-core one (a `ColumnSource`, streamed).

A MIN problem that asks for a sample no choice of candidates can see k times is infeasible
before any solve; `check_reachable` says so (`UnreachableSamplesError`, naming the samples and
`Problem.drop_unreachable`), and every solver calls it first.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from camplan.problems._checks import UnreachableSamplesError, few
from camplan.problems.columns import ColumnSource, CsrColumns

if TYPE_CHECKING:
    from camplan.problems.problem import Problem

__all__ = ["check_reachable", "grouped_coverage", "max_coverage"]


def max_coverage(problem: Problem) -> np.ndarray:
    """(M,) an upper bound on how often each sample can be seen by any feasible placement.

    Each location or exactly-one group contributes at most its best entry in the row
    (a candidate in several groups counts in the first); forced-out candidates count zero.
    With stereo, the number of allowed pairs seeing the sample. An out-of-core matrix is
    streamed block by block (`grouped_coverage`).
    """
    if problem.stereo is not None:
        return np.asarray(problem.stereo_pairs[1].sum(axis=1)).ravel()
    allowed = np.ones(problem.n_candidates, bool)
    allowed[problem.forced_out] = False
    if not (problem.groups.shape[0] or problem.exactly_one.shape[0]):
        return problem.matrix @ allowed.astype(np.float64)
    membership = sp.vstack([problem.groups, problem.exactly_one]).tocsc()
    label = np.full(problem.n_candidates, -1, np.int64)
    has_group = np.diff(membership.indptr) > 0
    label[has_group] = membership.indices[membership.indptr[:-1][has_group]]
    n_groups = membership.shape[0]
    if problem.out_of_core:
        return grouped_coverage(problem.matrix, label, allowed, n_groups)
    if "fractional" in problem.features:
        return grouped_coverage(CsrColumns(problem.matrix), label, allowed, n_groups)
    # In memory, 0/1 entries: a group's best entry is min(1, its row sum) — two sparse
    # products (the same counts as `grouped_coverage`, faster).
    grouped = (label >= 0) & allowed
    assignment = sp.csr_matrix(
        (np.ones(int(grouped.sum())), (np.flatnonzero(grouped), label[grouped])),
        shape=(problem.n_candidates, n_groups))
    per_group = (problem.matrix @ assignment).tocsr()
    np.minimum(per_group.data, 1.0, out=per_group.data)
    alone = ((label < 0) & allowed).astype(np.float64)
    return np.asarray(per_group.sum(axis=1)).ravel() + problem.matrix @ alone


def grouped_coverage(source: ColumnSource, label: np.ndarray, allowed: np.ndarray,
                     n_groups: int) -> np.ndarray:
    """(M,) Σ over groups of the group's best entry in each row, plus the entries of the
    ungrouped allowed candidates, read from ``source`` block by block.

    ``label`` (N,) int64: each candidate's group in [0, ``n_groups``) or −1 (none);
    ``allowed`` (N,) bool: candidates that count. A (row, group) pair is settled within its
    block when the group's allowed members all lie in the block's candidate range (blocks
    sharing a range hold disjoint rows, `camplan.problems.columns`); the entries of a group
    spanning several ranges wait until the blocks have passed its last member. Memory:
    O(one block) + O(N + M) + those waiting entries (cut to at most M per group at each new
    candidate range); when every group is a run of consecutive candidates (a location's
    poses, as in every bundled study), at most two groups are open at a time.
    """
    n_targets = source.shape[0]
    members = np.flatnonzero((label >= 0) & allowed)
    first = np.full(n_groups, label.size, np.int64)
    last = np.full(n_groups, -1, np.int64)
    np.minimum.at(first, label[members], members)
    np.maximum.at(last, label[members], members)
    total = np.zeros(n_targets)
    waiting: list[tuple[np.ndarray, np.ndarray]] = []

    def settle(keys: np.ndarray, values: np.ndarray) -> None:
        keys, values = _best_per_key(keys, values)
        total[:] += np.bincount(keys // n_groups, weights=values, minlength=n_targets)

    range_lo = -1
    for block in source.blocks(allowed):
        if waiting and block.cam_lo != range_lo:  # a new candidate range: settle what ended
            keys, values = _best_per_key(*map(np.concatenate, zip(*waiting, strict=True)))
            done = last[keys % n_groups] < block.cam_lo
            settle(keys[done], values[done])
            waiting = [(keys[~done], values[~done])]
        range_lo = block.cam_lo
        keep = allowed[block.cols]
        rows, cols, values = block.rows[keep], block.cols[keep], block.vals[keep]
        group = label[cols]
        alone = group < 0
        total += np.bincount(rows[alone], weights=values[alone], minlength=n_targets)
        rows, group, values = rows[~alone], group[~alone], values[~alone]
        keys = rows.astype(np.int64) * n_groups + group
        inside = (first[group] >= block.cam_lo) & (last[group] < block.cam_hi)
        settle(keys[inside], values[inside])
        waiting.append((keys[~inside], values[~inside]))
    if waiting:
        settle(*map(np.concatenate, zip(*waiting, strict=True)))
    return total


def _best_per_key(keys: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distinct keys sorted, the largest value of each)."""
    if not keys.size:
        return keys, values
    order = np.argsort(keys, kind="stable")
    keys, values = keys[order], values[order]
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    return keys[starts], np.maximum.reduceat(values, starts)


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
