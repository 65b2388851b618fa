"""Exact problem reductions applied before a model is built: identical target rows merged
(`collapse_rows`) and dominated candidates forced out (`without_dominated`).

`dominated_candidates` finds candidates that some optimal placement never needs: candidate i
is dominated by candidate d when

- d sees everything i sees, at least as well: a_jd ≥ a_ji for every sample j;
- d is not more expensive (only when costs matter: MIN, or FIX with a budget);
- d shares a location group with i and lies in no group that i is not in, so that swapping i
  for d in any feasible placement keeps every location group at most one camera;
- d is not forced out and i is not forced in.

Then replacing i by d in any feasible placement keeps it feasible (coverage counts only grow,
so MIN coverage, the coverage fraction p and tracking paths still hold; cameras and groups
are unchanged; the cost does not grow) and does not make the objective worse. Identical
candidates are tie-broken by index (the lowest survives). Domination is transitive, so forcing
every dominated candidate out keeps an optimal placement: the reduction is exact.

Candidates that see nothing are dominated too (FIX: they only cost a camera; MIN: they never
help). Families that look at candidates themselves rather than at their coverage —
exactly-one groups, connectivity, stereo pairs and localization — switch the reduction off.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from camplan.problems.problem import Problem

__all__ = [
    "BLIND",
    "REDUCIBLE_FEATURES",
    "collapse_rows",
    "dominated_candidates",
    "dominators",
    "lift",
    "without_dominated",
]

#: Problems using only these features can be reduced.
REDUCIBLE_FEATURES = frozenset({
    "costs", "cameras", "budget", "coverage", "penalty", "weights", "groups", "forced",
    "fractional", "tracking",
})


#: `dominators` code of a candidate that sees nothing (it is dropped, not replaced).
BLIND = -2


def dominators(problem: Problem) -> np.ndarray:
    """(N,) for every candidate: −1 when it is not dominated, `BLIND` (−2) when it sees
    nothing, else a surviving candidate that dominates it (see the module docstring). All −1
    when the problem uses a family the reduction does not cover. The work is one small sparse
    product per location group."""
    n = problem.n_candidates
    result = np.full(n, -1, np.int64)
    if problem.features - REDUCIBLE_FEATURES or n == 0:
        return result
    matrix = problem.matrix.tocsc()
    fractional = "fractional" in problem.features
    use_costs = problem.sense == "min" or problem.budget is not None
    costs = problem.costs
    forced_in = np.zeros(n, bool)
    forced_in[problem.forced_in] = True
    usable = np.ones(n, bool)
    usable[problem.forced_out] = False

    views = np.diff(matrix.indptr)
    # Blind candidates never help: FIX pays for them (σ ≥ 0), MIN gains no coverage.
    result[(views == 0) & ~forced_in & usable] = BLIND

    membership = problem.groups.tocsc()
    group_sets = [frozenset(membership.indices[membership.indptr[c]:membership.indptr[c + 1]])
                  for c in range(n)] if membership.shape[0] else []
    rows = problem.groups.tocsr()
    for g in range(rows.shape[0]):
        members = rows.indices[rows.indptr[g]:rows.indptr[g + 1]]
        members = members[usable[members] & (views[members] > 0)]
        if members.size < 2:
            continue
        sub = matrix[:, members]
        if fractional:
            dense = sub.toarray()
            overlap = np.stack([np.minimum(dense[:, [a]], dense).sum(axis=0)
                                for a in range(members.size)])
            own = dense.sum(axis=0)
            covers = np.isclose(overlap, own[:, None], rtol=0, atol=1e-12)
        else:
            overlap = (sub.T @ sub).toarray()
            own = np.diag(overlap)
            covers = overlap == own[:, None]  # covers[a, b]: b sees everything a sees
        np.fill_diagonal(covers, False)
        member_costs = costs[members]
        if use_costs:
            covers &= member_costs[None, :] <= member_costs[:, None]
        # Strictly better (sees more, or is cheaper), or identical and of lower index: a
        # strict order, so chains end in a surviving candidate.
        identical = covers & covers.T
        if use_costs:
            identical &= member_costs[None, :] == member_costs[:, None]
        covers &= ~identical | (members[None, :] < members[:, None])
        for a, b in zip(*np.nonzero(covers), strict=True):
            i, d = members[a], members[b]
            if result[i] == -1 and not forced_in[i] and group_sets[d] <= group_sets[i]:
                result[i] = d
    # Follow chains to a surviving dominator (domination is transitive).
    for i in np.flatnonzero(result >= 0):
        d = result[i]
        while result[d] >= 0:
            d = result[d]
        result[i] = d
    return result


def dominated_candidates(problem: Problem) -> np.ndarray:
    """Sorted indices of the candidates that can be forced out without changing the optimum
    (dominated or blind; see `dominators`)."""
    return np.flatnonzero(dominators(problem) != -1).astype(np.int64)


def without_dominated(problem: Problem) -> tuple[Problem, np.ndarray]:
    """(the problem with its dominated candidates forced out, `dominators`). The problem is
    returned unchanged when nothing is dominated."""
    dominator = dominators(problem)
    dominated = np.flatnonzero(dominator != -1)
    if not dominated.size:
        return problem, dominator
    return problem.replace(forced_out=np.union1d(problem.forced_out, dominated)), dominator


def lift(placement: np.ndarray, dominator: np.ndarray) -> np.ndarray:
    """A placement of the reduced problem from one of the original: every dominated candidate
    replaced by its dominator (blind ones dropped). Feasible stays feasible, and the objective
    does not get worse (FIX) or grow (MIN)."""
    placement = np.asarray(placement, dtype=np.int64)
    swapped = dominator[placement]
    kept = np.where(swapped == -1, placement, swapped)
    return np.unique(kept[kept >= 0])


def collapse_rows(problem: Problem) -> tuple[Problem, np.ndarray]:
    """Merge identical target rows into one row carrying the summed weight.

    Returns (reduced problem, inverse) with inverse (M,) the reduced row of every original
    row. Exact: identical rows are seen by the same placements, so every objective, bound
    and constraint is unchanged (tracking paths count the merged samples). Identical rows
    are found by hashing every row with two random projections, then verified exactly.
    """
    key = problem.counting_matrix
    representatives, inverse = _identical_rows(key)
    if representatives.size == problem.n_targets:
        return problem, np.arange(problem.n_targets)
    weights = np.bincount(inverse, weights=problem.weights, minlength=representatives.size)
    reduced = problem.replace(
        matrix=problem.matrix[representatives],
        weights=weights,
        tracking=None if problem.tracking is None
        else problem.tracking.merge_rows(inverse, representatives.size),
        target_positions=None if problem.target_positions is None
        else problem.target_positions[representatives],
        target_ids=problem.target_ids[representatives],
    )
    if problem.stereo is not None:
        # Pair coverage depends on each row alone, so the reduced rows are a row subset.
        pairs, pair_matrix = problem.stereo_pairs
        reduced.__dict__["stereo_pairs"] = (pairs, pair_matrix[representatives])
    return reduced, inverse


def _identical_rows(matrix: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray]:
    """(first row of every distinct row, sorted; inverse (M,) into that list)."""
    n_rows, n_columns = matrix.shape
    if n_rows == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    # Two random projections + the row length identify a row; canonical CSR (sorted indices)
    # makes the floating-point sums of equal rows bitwise equal.
    rng = np.random.default_rng(20080917)
    projections = rng.random((n_columns, 2)) + 0.5
    signature = np.column_stack([np.diff(matrix.indptr), matrix @ projections])
    _, first, inverse = np.unique(signature, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    representatives, inverse = first[order], rank[inverse]
    if (matrix != matrix[representatives[inverse]]).nnz:
        # A hash collision (never seen in practice): fall back to exact row bytes.
        keys = [matrix.indices[a:b].tobytes() + matrix.data[a:b].tobytes()
                for a, b in zip(matrix.indptr[:-1], matrix.indptr[1:], strict=True)]
        seen: dict[bytes, int] = {}
        inverse = np.array([seen.setdefault(key, len(seen)) for key in keys])
        representatives = np.unique(inverse, return_index=True)[1]
    return representatives.astype(np.int64), inverse.astype(np.int64)
