"""The one packing rule of the approximate solvers: which candidates may join a placement.

Packing constraints — camera limit m, budget B, location groups (at most one camera each),
exactly-one groups, forced in/out — are never broken by a move of a search; a move that would
break one is rejected before it is evaluated. Two forms of the same rule:

- `Packing` (Python, vectorized): a placement built one camera at a time (greedy, the LP
  rounding's repair, random starts), with room kept for one camera in every exactly-one group
  not yet served;
- `can_enter` (numba): one addition or exchange inside a kernel (swap, metropolis, marginal).

Both allow the budget `BUDGET_SLACK`, the one slack of `camplan.problems.BUDGET_TOLERANCE`
shared with `Problem.is_feasible`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from camplan.problems import BUDGET_TOLERANCE, Problem
from camplan.solvers._counts import apply_column, column_counts, covered_value, jit_inline
from camplan.solvers._coverage import CoverageModel, Scoring

__all__ = ["BUDGET_SLACK", "Packing", "can_add", "can_enter", "fits_budget", "random_placement"]

#: Absolute slack on the budget: half of `Problem.is_feasible`'s, so that the different
#: summation order of an incremental cost sum can never accept a placement it rejects.
BUDGET_SLACK = BUDGET_TOLERANCE / 2


@jit_inline
def fits_budget(cost_sum, budget):
    """Whether a cost sum keeps the budget (with `BUDGET_SLACK`; the kernels' form of the
    comparison `Packing` makes on arrays)."""
    return cost_sum <= budget + BUDGET_SLACK


class Packing:
    """Which candidates may still be added to a placement built one camera at a time (greedy,
    random starts): not chosen, not forced out, none of its location/exactly-one groups holds a
    camera, and after adding it the camera limit and the budget still leave room for one
    camera (the cheapest allowed one, for the budget) in every exactly-one group not yet
    served. O(N) vectorized (`eligible_mask`), O(groups of one candidate) per `is_eligible`.
    The slack only shrinks as cameras are added, so an ineligible candidate stays so."""

    def __init__(self, problem: Problem, model: CoverageModel) -> None:
        self.model = model
        n = model.n_candidates
        self.chosen = np.zeros(n, bool)
        self.blocked = ~model.allowed.copy()
        self.n_chosen = 0
        self.cost_sum = 0.0
        self.exactly_one = sp.csc_matrix(problem.exactly_one)  # (E, N)
        self.exactly_one_rows = sp.csr_matrix(problem.exactly_one)
        n_exactly_one = problem.exactly_one.shape[0]
        self.unserved = np.ones(n_exactly_one, bool)
        self.simple = n_exactly_one == 0 and math.isinf(model.budget)
        self._reserved: tuple[int, float] | None = None
        self._blocked_list = self.blocked.tolist()  # fast scalar lookups for is_eligible
        # Cheapest allowed member of every exactly-one group (its share of the budget).
        cheapest = np.full(n_exactly_one, math.inf)
        coo = self.exactly_one.tocoo()
        keep = model.allowed[coo.col]
        np.minimum.at(cheapest, coo.row[keep], model.costs[coo.col[keep]])
        self.cheapest = np.where(np.isfinite(cheapest), cheapest, 0.0)

    def _reserve(self) -> tuple[int, float]:
        """(exactly-one groups not served yet, their cheapest members' total cost)."""
        if self._reserved is None:
            self._reserved = (int(self.unserved.sum()),
                              float(self.cheapest[self.unserved].sum()))
        return self._reserved

    def eligible_mask(self) -> np.ndarray:
        """(N,) bool: the candidates that may be added now."""
        model = self.model
        eligible = ~(self.blocked | self.chosen)
        if not eligible.any():
            return eligible
        reserve_count, reserve_cost = self._reserve()
        if self.unserved.size:
            unserved = self.unserved.astype(np.float64)
            own_count = self.exactly_one.T @ unserved
            own_cost = self.exactly_one.T @ (self.cheapest * unserved)
        else:
            own_count = own_cost = 0.0
        eligible &= self.n_chosen + 1 + (reserve_count - own_count) <= model.max_cameras
        if math.isfinite(model.budget):
            eligible &= (self.cost_sum + model.costs + (reserve_cost - own_cost)
                         <= model.budget + BUDGET_SLACK)
        return eligible

    def is_eligible(self, candidate: int) -> bool:
        """`eligible_mask` for one candidate."""
        model = self.model
        if self._blocked_list[candidate]:
            return False
        if self.simple:
            return self.n_chosen < model.max_cameras
        reserve_count, reserve_cost = self._reserve()
        start, end = self.exactly_one.indptr[candidate], self.exactly_one.indptr[candidate + 1]
        own = self.exactly_one.indices[start:end]
        own = own[self.unserved[own]]
        if self.n_chosen + 1 + reserve_count - own.size > model.max_cameras:
            return False
        return not (math.isfinite(model.budget) and
                    self.cost_sum + model.costs[candidate] + reserve_cost
                    - self.cheapest[own].sum() > model.budget + BUDGET_SLACK)

    def add(self, candidate: int) -> None:
        model = self.model
        self.chosen[candidate] = True
        self.n_chosen += 1
        self.cost_sum += float(model.costs[candidate])
        for p in range(model.member_ptr[candidate], model.member_ptr[candidate + 1]):
            group = model.member_groups[p]
            members = model.group_members[model.group_ptr[group]:model.group_ptr[group + 1]]
            self.blocked[members] = True
            for member in members.tolist():
                self._blocked_list[member] = True
        start, end = self.exactly_one.indptr[candidate], self.exactly_one.indptr[candidate + 1]
        self.unserved[self.exactly_one.indices[start:end]] = False
        self._blocked_list[candidate] = True
        self._reserved = None

    def remove(self, candidate: int) -> None:
        """Undo `add` for pruning (only used on candidates outside exactly-one groups)."""
        model = self.model
        self.chosen[candidate] = False
        self.n_chosen -= 1
        self.cost_sum -= float(model.costs[candidate])
        self._reserved = None


def random_placement(problem: Problem, model: CoverageModel, rng: np.random.Generator,
                     scoring: Scoring | None = None) -> np.ndarray:
    """A random placement that keeps every packing constraint (sorted indices).

    Forced-in cameras, then one random member of every exactly-one group, then candidates in
    random order while the camera limit/budget allows. FIX without any limit: every candidate
    with probability 1/2. MIN: random candidates until the requirement holds (``scoring``).
    """
    packing = Packing(problem, model)
    for candidate in np.flatnonzero(model.forced):
        packing.add(int(candidate))
    rows = packing.exactly_one_rows
    for group in rng.permutation(rows.shape[0]):
        if not packing.unserved[group]:
            continue
        members = rows.indices[rows.indptr[group]:rows.indptr[group + 1]]
        for candidate in rng.permutation(members):
            if packing.is_eligible(int(candidate)):
                packing.add(int(candidate))
                break
    unlimited = problem.cameras is None and problem.budget is None
    is_min = problem.sense == "min"
    counts = covered = None
    if is_min:
        scoring = scoring or model.scoring(problem)
        chosen = np.flatnonzero(packing.chosen)
        counts = column_counts(*model.columns, chosen, model.n_targets)
        covered = covered_value(counts, scoring.row_value, model.threshold)
    for candidate in rng.permutation(model.n_candidates):
        if is_min and covered >= scoring.feasible_from:
            break
        if not is_min and unlimited and rng.random() < 0.5:
            continue
        if packing.is_eligible(int(candidate)):
            packing.add(int(candidate))
            if is_min:
                covered += apply_column(int(candidate), 1.0, counts, scoring.row_value,
                                        model.threshold, *model.columns)
    return np.flatnonzero(packing.chosen)



@jit_inline
def _in_groups_of(group, candidate, member_ptr, member_groups):
    for p in range(member_ptr[candidate], member_ptr[candidate + 1]):
        if member_groups[p] == group:
            return True
    return False


@jit_inline
def can_add(into, chosen, occupancy, cost_sum, n_chosen, packing):
    """Whether adding ``into`` keeps every packing constraint: not chosen, not forced out,
    camera limit, budget, and none of its location/exactly-one groups occupied."""
    if chosen[into] or not packing.allowed[into] or n_chosen + 1 > packing.max_cameras:
        return False
    if not fits_budget(cost_sum + packing.costs[into], packing.budget):
        return False
    for p in range(packing.member_ptr[into], packing.member_ptr[into + 1]):
        if occupancy[packing.member_groups[p]] > 0:
            return False
    return True


@jit_inline
def can_enter(into, out, chosen, occupancy, cost_sum, n_chosen, packing):
    """Whether a search move keeps every packing constraint: a pure addition (``out`` = −1)
    is `can_add` of a candidate outside exactly-one groups (they are served already); an
    exchange needs the same exactly-one groups at both ends, the budget after the exchange,
    and ``into``'s groups free once ``out`` has left them."""
    member_ptr, member_groups, signature = (packing.member_ptr, packing.member_groups,
                                            packing.signature)
    allowed, costs, budget = packing.allowed, packing.costs, packing.budget
    if out < 0:
        return signature[into] == -1 and can_add(into, chosen, occupancy, cost_sum, n_chosen,
                                                 packing)
    if chosen[into] or not allowed[into] or signature[into] != signature[out]:
        return False
    if not fits_budget(cost_sum - costs[out] + costs[into], budget):
        return False
    for p in range(member_ptr[into], member_ptr[into + 1]):
        group = member_groups[p]
        load = occupancy[group]
        if _in_groups_of(group, out, member_ptr, member_groups):
            load -= 1
        if load > 0:
            return False
    return True
