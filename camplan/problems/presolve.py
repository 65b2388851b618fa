"""Coverage-aware presolve: exact reductions of a `Problem` before a model is built.

After Lv, Yu, Liang, Chen & Dai, "Presolving and cutting planes for the generalized maximal
covering location problem", EJOR (2025). `presolve` applies, in order:

1. **Row aggregation** — identical target rows become one row with the summed weight
   (`Problem.collapsed`). Valid for every k, both senses.
2. **Grouped column dominance** — candidate i is forced out when a candidate d of the same
   location group sees at least what i sees and costs no more (`camplan.problems.reductions`).
   Valid for every k: i and d can never be chosen together, so swapping i for d keeps every
   count.
3. **Column dominance** (their facility dominance) — the same test between *any* two
   candidates, with d in no location group that i is not in. **Valid for k = 1 only**: with
   both chosen, i adds nothing a sample needs once d sees it; for k ≥ 2 the second view of i
   is exactly what the sample needs (k distinct cameras), so the rule is skipped there.
4. **Row dominance** (their customer dominance) — MIN without a coverage fraction (every
   sample must be seen k times): a row whose candidates include all candidates of another row
   is implied by it and dropped. Valid for every k (a count over a superset is at least the
   count over the subset); not valid for FIX or MIN with p, where every row's weight counts.

Their two-customer inequalities x_j + x_l ≤ 1 + Σ_{i∈N(j)∩N(l)} y_i hold only when at most
one camera can serve N(j) ∪ N(l) (a single facility, or one location group); they cut the
compact model's x variables, which the Benders master (`bip-benders`) does not have, and its
cuts already give θ_B = f_B(y) at every integer point — so they are not added here.

Exactly-one groups, connectivity, stereo, localization and tracking switch rules 3–4 off
(they look at candidates, or at rows, by identity). Column dominance compares all pairs
through one sparse product AᵀA, so it is skipped above `MAX_PAIRWISE` candidates; row
dominance through AAᵀ, skipped above `MAX_ROW_PAIRWISE` rows.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from camplan.problems.problem import Problem
from camplan.problems.reductions import follow_chains, without_dominated

__all__ = ["MAX_PAIRWISE", "MAX_ROW_PAIRWISE", "PresolveReport", "column_dominators",
           "dominated_rows", "presolve"]

#: Column dominance builds the (N, N) overlap AᵀA; above this many candidates it is skipped.
MAX_PAIRWISE = 5000
#: Row dominance builds the (M, M) overlap AAᵀ; above this many rows it is skipped.
MAX_ROW_PAIRWISE = 20000

#: Problems using only these features get rules 3 and 4.
_PAIRWISE_FEATURES = frozenset({"costs", "cameras", "budget", "coverage", "penalty", "weights",
                                "groups", "forced"})


@dataclass
class PresolveReport:
    """What `presolve` did. ``dominator``: (N,) −1 (kept), −2 (blind), or the surviving candidate
    that replaces it (`camplan.problems.reductions.lift` maps placements)."""

    rows: int
    collapsed_rows: int
    final_rows: int
    grouped_dominated: int
    column_dominated: int
    dominated_rows: int
    dominator: np.ndarray = field(repr=False)

    def summary(self) -> str:
        return (f"rows {self.rows} → {self.collapsed_rows} collapsed → {self.final_rows}; "
                f"candidates forced out: {self.grouped_dominated} by group dominance, "
                f"{self.column_dominated} by column dominance; {self.dominated_rows} "
                "dominated rows dropped")


def column_dominators(problem: Problem) -> np.ndarray:
    """(N,) rule 3 for a k = 1 problem with 0/1 entries: −1, or a surviving candidate that
    dominates it (sees a superset, costs no more when costs matter, lies in no group the
    dominated one is not in, is not forced out; the dominated one is not forced in). Strict
    order: a superset, or cheaper, or identical and of lower index."""
    n = problem.n_candidates
    result = np.full(n, -1, np.int64)
    if (problem.k != 1 or problem.features - _PAIRWISE_FEATURES or n > MAX_PAIRWISE
            or n < 2):
        return result
    usable = np.ones(n, bool)
    usable[problem.forced_out] = False
    matrix = problem.matrix.tocsc()
    own = np.diff(matrix.indptr).astype(np.float64)
    overlap = (matrix.T @ matrix).tocoo()
    i, d, shared = overlap.row, overlap.col, overlap.data
    keep = (i != d) & (shared == own[i]) & usable[d] & usable[i] & (own[i] > 0)
    if problem.sense == "min" or problem.budget is not None:
        keep &= problem.costs[d] <= problem.costs[i]
    forced_in = np.zeros(n, bool)
    forced_in[problem.forced_in] = True
    keep &= ~forced_in[i]
    i, d = i[keep], d[keep]
    strict = (own[d] > own[i]) | (problem.costs[d] < problem.costs[i]) | (d < i)
    i, d = i[strict], d[strict]
    if problem.groups.shape[0] and i.size:
        # d's groups ⊆ i's groups: |groups(d) ∩ groups(i)| = |groups(d)|.
        membership = problem.groups.tocsc()
        common = np.asarray((membership[:, d].multiply(membership[:, i])).sum(axis=0)).ravel()
        fits = common == np.diff(membership.indptr)[d]
        i, d = i[fits], d[fits]
    # Each dominated candidate keeps its dominator seeing the most (ties: lowest index).
    order = np.lexsort((d, -own[d], i))
    i, d = i[order], d[order]
    first = np.r_[True, i[1:] != i[:-1]] if i.size else np.zeros(0, bool)
    result[i[first]] = d[first]
    return follow_chains(result)


def dominated_rows(problem: Problem) -> np.ndarray:
    """Sorted rows that rule 4 drops (MIN without p only; empty otherwise): row l is dropped
    when another kept row j has N(j) ⊆ N(l) (ties between identical rows keep the first)."""
    if (problem.sense != "min" or problem.coverage is not None
            or problem.features - _PAIRWISE_FEATURES - {"fractional"}
            or "fractional" in problem.features or not 2 <= problem.n_targets <= MAX_ROW_PAIRWISE):
        return np.zeros(0, np.int64)
    matrix = problem.matrix.tocsr()
    size = np.diff(matrix.indptr).astype(np.float64)
    overlap = (matrix @ matrix.T).tocoo()
    j, l_, shared = overlap.row, overlap.col, overlap.data
    implied = (j != l_) & (shared == size[j]) & ((size[l_] > size[j]) | (j < l_))
    return np.unique(l_[implied]).astype(np.int64)


def presolve(problem: Problem) -> tuple[Problem, PresolveReport]:
    """(the reduced problem, what was done); see the module docstring. The reduced problem has
    the same candidates (dominated ones forced out) and the same optimum; its rows are a
    collapsed subset, so map placements back with `camplan.problems.reductions.lift`."""
    collapsed, _ = problem.collapsed()
    grouped, first = without_dominated(collapsed)
    second = column_dominators(grouped)
    dominator = first.copy()
    newly = second >= 0
    dominator[newly] = second[newly]
    chained = dominator >= 0
    follow = second[dominator[chained]]
    dominator[np.flatnonzero(chained)[follow >= 0]] = follow[follow >= 0]
    reduced = grouped
    if newly.any():
        reduced = grouped.replace(forced_out=np.union1d(grouped.forced_out,
                                                        np.flatnonzero(newly)))
    rows = dominated_rows(reduced)
    if rows.size:
        reduced = reduced.select_targets(np.setdiff1d(np.arange(reduced.n_targets), rows))
    report = PresolveReport(
        rows=problem.n_targets, collapsed_rows=collapsed.n_targets,
        final_rows=reduced.n_targets,
        grouped_dominated=int(np.count_nonzero(first != -1)),
        column_dominated=int(np.count_nonzero(newly)), dominated_rows=int(rows.size),
        dominator=dominator)
    return reduced, report
