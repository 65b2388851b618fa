"""Shared machinery of the approximate solvers (greedy, swap, marginal, metropolis, annealing).

Everything here works on per-target coverage counts c (M,) = A b kept incrementally, so that
the effect of adding, removing or exchanging cameras costs the non-zeros of the columns
involved, never a re-evaluation of the whole placement:

- `CoverageModel` (one per `Problem`, cached): the coverage matrix column-wise (CSC) and
  row-wise (CSR) as plain arrays, the packing constraints as per-candidate group lists, and
  the costs and limits; `Scoring` says what the search maximizes.
- numba kernels (compiled with ``cache=True`` on first use, see `warm_up`): coverage counts,
  the submodular surrogate gain of greedy, the exact change of Σ r_j x_j for any
  (remove, add) move by a merge walk of the two sorted columns, Metropolis chunks, the best
  1-exchange of the swap heuristic and the marginal sampler's draws.

Notation: A (M targets × N candidates) with entries a_ji ∈ [0, 1]; a sample is *covered*
(x_j = 1) when c_j ≥ k − COVERAGE_TOLERANCE; r (M,) the value of covering a sample (FIX:
the weights ρ; MIN: 1 per sample when all must be covered, ρ with a coverage fraction p).

The searched score of a placement b is (`Scoring`)

    score(b) = reward · W(b) − Σ_i term_i b_i − λ · max(0, R − W(b)),   W(b) = Σ_j r_j x_j,

FIX: reward 1, term = σ (the per-camera penalty of eq. 3.16), λ = 0, so score = objective.
MIN: reward 0, term = cost, λ > 0, R the required covered value, so score = −cost on feasible
placements and infeasible ones pay λ per unit of shortfall.

Packing constraints (cameras m, budget, location groups, exactly-one groups, forced in/out)
are never violated by a move: a move that would break one is rejected before evaluation.

Random numbers in the kernels come from splitmix64 on a one-element uint64 state array, so a
seed fixes every run regardless of other numba code.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from typing import ClassVar

import numba
import numpy as np
import scipy.sparse as sp

from camplan.problems import COVERAGE_TOLERANCE, Problem

__all__ = [
    "BUDGET_SLACK",
    "CoverageModel",
    "Packing",
    "Scoring",
    "State",
    "column_counts",
    "marginal_orders",
    "move_delta",
    "new_rng",
    "random_placement",
    "warm_up",
]

#: Absolute slack on the budget (`Problem.is_feasible` allows 1e-9; half of it absorbs the
#: different summation order of the incremental cost sum).
BUDGET_SLACK = 5e-10

#: Features every approximate solver handles (the optional families are left to the BIP).
SUPPORTED_FEATURES = frozenset({
    "costs", "cameras", "budget", "coverage", "penalty", "weights", "groups", "exactly_one",
    "forced", "fractional",
})

_jit = numba.njit(cache=True, nogil=True)
_jit_inline = numba.njit(cache=True, nogil=True, inline="always")


# ---------------------------------------------------------------------------- random numbers


@_jit_inline
def _next_u64(rng):
    rng[0] += np.uint64(0x9E3779B97F4A7C15)
    z = rng[0]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@_jit_inline
def _uniform(rng):
    """Uniform float in [0, 1)."""
    return np.float64(_next_u64(rng) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@_jit_inline
def _below(rng, n):
    """Uniform integer in [0, n), n ≥ 1."""
    value = np.int64(_uniform(rng) * n)
    return value if value < n else n - 1


def new_rng(seed: int, stream: int = 0) -> np.ndarray:
    """A kernel random state (uint64 (1,)) from a seed and a stream number."""
    words = np.random.SeedSequence([int(seed), int(stream)]).generate_state(2, np.uint64)
    return np.array([words[0] ^ (words[1] << np.uint64(1))], dtype=np.uint64)


# ---------------------------------------------------------------------------- the model


@dataclass(frozen=True)
class Scoring:
    """What a search maximizes; see the module docstring.

    ``row_value``: (M,) r_j; ``reward``: 1 (FIX) or 0 (MIN); ``camera_term``: (N,) σ or cost
    per chosen camera; ``shortfall_weight``: λ ≥ 0 per unit of R − W; ``requirement``: R;
    ``feasible_from``: W at which a placement counts as meeting the requirement (R minus a
    tolerance; −inf for FIX).
    """

    row_value: np.ndarray
    reward: float
    camera_term: np.ndarray
    shortfall_weight: float
    requirement: float
    feasible_from: float

    def score(self, covered_value: float, term_sum: float) -> float:
        shortfall = max(self.requirement - covered_value, 0.0) if self.shortfall_weight else 0.0
        return self.reward * covered_value - term_sum - self.shortfall_weight * shortfall

    def as_tuple(self) -> tuple:
        return (self.row_value, float(self.reward), self.camera_term,
                float(self.shortfall_weight), float(self.requirement), float(self.feasible_from))


@dataclass(eq=False)
class CoverageModel:
    """The arrays the kernels need, built once per `Problem` (`CoverageModel.of`).

    Shapes: ``col_ptr`` (N+1,) int64, ``col_rows`` (nnz,) int32 sorted within each column,
    ``col_vals`` (nnz,) float64 — A column-wise; ``row_ptr``/``row_cols``/``row_vals`` the same
    row-wise. ``member_ptr`` (N+1,) int64 / ``member_groups`` int32: the location and
    exactly-one groups of every candidate (exactly-one groups numbered after the location
    groups); ``group_ptr``/``group_members``: the candidates of every group;
    ``signature`` (N,) int64: a label of the set of exactly-one groups a candidate belongs to
    (−1: none) — an exchange keeps every exactly-one group satisfied iff both ends share it;
    ``allowed`` (N,) bool: not forced out; ``forced`` (N,) bool: forced in; ``costs`` (N,);
    ``budget``: float (inf without); ``max_cameras``: int (N without).
    """

    problem_sense: str
    n_targets: int
    n_candidates: int
    k: float
    threshold: float
    weights: np.ndarray
    col_ptr: np.ndarray
    col_rows: np.ndarray
    col_vals: np.ndarray
    row_ptr: np.ndarray
    row_cols: np.ndarray
    row_vals: np.ndarray
    member_ptr: np.ndarray
    member_groups: np.ndarray
    group_ptr: np.ndarray
    group_members: np.ndarray
    n_location_groups: int
    n_exactly_one: int
    signature: np.ndarray
    allowed: np.ndarray
    forced: np.ndarray
    costs: np.ndarray
    budget: float
    max_cameras: int
    penalty: float
    _neighbours: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    _cache: ClassVar[weakref.WeakKeyDictionary] = weakref.WeakKeyDictionary()

    @classmethod
    def of(cls, problem: Problem) -> CoverageModel:
        """The (cached) model of ``problem``; building it copies A once column-wise."""
        model = cls._cache.get(problem)
        if model is None:
            model = cls._build(problem)
            cls._cache[problem] = model
        return model

    @classmethod
    def _build(cls, problem: Problem) -> CoverageModel:
        n_targets, n_candidates = problem.matrix.shape
        csr = problem.matrix
        csc = csr.tocsc()
        csc.sort_indices()
        membership = sp.vstack([problem.groups, problem.exactly_one]).tocsr()
        by_candidate = membership.tocsc()
        by_candidate.sort_indices()
        n_location = problem.groups.shape[0]
        signature = np.full(n_candidates, -1, np.int64)
        exactly_one = problem.exactly_one.tocsc()
        in_exactly_one = np.diff(exactly_one.indptr) > 0
        if in_exactly_one.any():
            keys = [exactly_one.indices[exactly_one.indptr[i]:exactly_one.indptr[i + 1]].tobytes()
                    for i in np.flatnonzero(in_exactly_one)]
            labels: dict[bytes, int] = {}
            signature[in_exactly_one] = [labels.setdefault(key, len(labels)) for key in keys]
        allowed = np.ones(n_candidates, bool)
        allowed[problem.forced_out] = False
        forced = np.zeros(n_candidates, bool)
        forced[problem.forced_in] = True
        return cls(
            problem_sense=problem.sense,
            n_targets=n_targets,
            n_candidates=n_candidates,
            k=float(problem.k),
            threshold=float(problem.k) - COVERAGE_TOLERANCE,
            weights=np.array(problem.weights, dtype=np.float64),
            col_ptr=csc.indptr.astype(np.int64),
            col_rows=csc.indices.astype(np.int32),
            col_vals=np.array(csc.data, dtype=np.float64),
            row_ptr=csr.indptr.astype(np.int64),
            row_cols=csr.indices.astype(np.int32),
            row_vals=np.array(csr.data, dtype=np.float64),
            member_ptr=by_candidate.indptr.astype(np.int64),
            member_groups=by_candidate.indices.astype(np.int32),
            group_ptr=membership.indptr.astype(np.int64),
            group_members=membership.indices.astype(np.int32),
            n_location_groups=n_location,
            n_exactly_one=problem.exactly_one.shape[0],
            signature=signature,
            allowed=allowed,
            forced=forced,
            costs=np.array(problem.costs, dtype=np.float64),
            budget=math.inf if problem.budget is None else float(problem.budget),
            max_cameras=n_candidates if problem.cameras is None else int(problem.cameras),
            penalty=float(problem.penalty),
        )

    # -------------------------------------------------------------- tuples for the kernels

    @property
    def columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.col_ptr, self.col_rows, self.col_vals

    @property
    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.row_ptr, self.row_cols, self.row_vals

    @property
    def packing(self) -> tuple:
        return (self.member_ptr, self.member_groups, self.signature, self.allowed, self.costs,
                float(self.budget), int(self.max_cameras))

    @property
    def n_groups(self) -> int:
        return self.n_location_groups + self.n_exactly_one

    @property
    def fixed_size(self) -> bool:
        """FIX with only a camera limit and no penalty: every move keeps the camera count (an
        added camera never lowers the objective, a removed one never raises it)."""
        return self.problem_sense == "fix" and self.penalty == 0 and math.isinf(self.budget)

    def scoring(self, problem: Problem, shortfall_weight: float | None = None) -> Scoring:
        """The `Scoring` of ``problem`` (MIN: λ defaults to `default_shortfall_weight`)."""
        if problem.sense == "fix":
            return Scoring(self.weights, 1.0, np.full(self.n_candidates, self.penalty), 0.0,
                           0.0, -math.inf)
        if problem.coverage is None:
            row_value = np.ones(self.n_targets)
            requirement = float(self.n_targets)
            slack = 0.5
        else:
            row_value = self.weights
            total = float(self.weights.sum())
            requirement = problem.coverage * total
            slack = 1e-9 * total
        weight = (default_shortfall_weight(self, row_value) if shortfall_weight is None
                  else float(shortfall_weight))
        return Scoring(row_value, 0.0, self.costs, weight, requirement, requirement - slack)

    def neighbours(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """(ptr (N+1,), idx) CSR: for every candidate the ``count`` candidates sharing the most
        target samples with it (ties: lower index), itself excluded. Costs Σ_j (row nnz)²."""
        if count not in self._neighbours:
            a = sp.csr_matrix((np.ones_like(self.row_vals), self.row_cols, self.row_ptr),
                              shape=(self.n_targets, self.n_candidates))
            shared = (a.T @ a).tocsr()
            shared.setdiag(0)
            shared.eliminate_zeros()
            ptr = np.zeros(self.n_candidates + 1, np.int64)
            picks = []
            for i in range(self.n_candidates):
                start, end = shared.indptr[i], shared.indptr[i + 1]
                cols, vals = shared.indices[start:end], shared.data[start:end]
                order = np.lexsort((cols, -vals))[:count]
                picks.append(cols[order].astype(np.int32))
                ptr[i + 1] = ptr[i] + order.size
            idx = np.concatenate(picks) if picks else np.zeros(0, np.int32)
            self._neighbours[count] = (ptr, idx.astype(np.int32))
        return self._neighbours[count]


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


def default_shortfall_weight(model: CoverageModel, row_value: np.ndarray) -> float:
    """λ for MIN: twice the largest camera cost per smallest positive unit of row value, so
    that no saving in cost pays for losing a whole sample."""
    positive = row_value[row_value > 0]
    unit = float(positive.min()) if positive.size else 1.0
    largest = float(model.costs.max()) if model.n_candidates else 1.0
    return 2.0 * max(largest, 1e-9) / unit + 1.0


# ---------------------------------------------------------------------------- counts


@_jit
def column_counts(col_ptr, col_rows, col_vals, chosen, n_targets):
    """(M,) coverage counts Σ_{i ∈ chosen} a_ji of the candidate indices ``chosen``."""
    counts = np.zeros(n_targets)
    for c in chosen:
        for p in range(col_ptr[c], col_ptr[c + 1]):
            counts[col_rows[p]] += col_vals[p]
    return counts


@_jit
def covered_value(counts, row_value, threshold):
    """W = Σ_j r_j [c_j ≥ threshold]."""
    total = 0.0
    for j in range(counts.size):
        if counts[j] >= threshold:
            total += row_value[j]
    return total


@_jit_inline
def apply_column(column, sign, counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """Add (sign +1) or remove (−1) one camera's column from ``counts``; returns ΔW."""
    delta = 0.0
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        before = counts[j]
        after = before + sign * col_vals[p]
        counts[j] = after
        # Branch-free: crossings are frequent and unpredictable for small k.
        delta += row_value[j] * (np.float64(after >= threshold) - np.float64(before >= threshold))
    return delta


@_jit_inline
def move_delta(out, into, counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """ΔW of removing candidate ``out`` and adding ``into`` (either −1 for none).

    A merge walk of the two sorted columns: O(nnz(out) + nnz(into)), counts untouched.
    """
    p = col_ptr[out] if out >= 0 else 0
    p_end = col_ptr[out + 1] if out >= 0 else 0
    q = col_ptr[into] if into >= 0 else 0
    q_end = col_ptr[into + 1] if into >= 0 else 0
    delta = 0.0
    while p < p_end or q < q_end:
        if q >= q_end or (p < p_end and col_rows[p] < col_rows[q]):
            j = col_rows[p]
            after = counts[j] - col_vals[p]
            p += 1
        elif p >= p_end or col_rows[q] < col_rows[p]:
            j = col_rows[q]
            after = counts[j] + col_vals[q]
            q += 1
        else:
            j = col_rows[p]
            after = counts[j] - col_vals[p] + col_vals[q]
            p += 1
            q += 1
        was = counts[j] >= threshold
        now = after >= threshold
        if was != now:
            delta += row_value[j] if now else -row_value[j]
    return delta


@_jit_inline
def addition_delta(column, counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """ΔW of adding ``column`` to ``counts`` (read only): one straight, branch-free pass
    over its non-zeros."""
    delta = 0.0
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        count = counts[j]
        delta += row_value[j] * (np.float64(count + col_vals[p] >= threshold)
                                 - np.float64(count >= threshold))
    return delta


# ---------------------------------------------------------------------------- greedy gains


@_jit_inline
def surrogate_gain(column, counts, row_value, k, threshold, col_ptr, col_rows, col_vals):
    """Σ_j r_j (min(c_j + a_ji, k) − c_j) over the samples not yet covered: the increase of the
    submodular surrogate Σ_j r_j min(c_j, k) ("every sample split into k instances")."""
    gain = 0.0
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        count = counts[j]
        if count < threshold:
            after = count + col_vals[p]
            gain += row_value[j] * ((after if after < k else k) - count)
    return gain


@_jit
def surrogate_gains(eligible, counts, row_value, k, threshold, col_ptr, col_rows, col_vals):
    """(N,) `surrogate_gain` of every eligible candidate (0 elsewhere), O(nnz)."""
    n = col_ptr.size - 1
    gains = np.zeros(n)
    for i in range(n):
        if eligible[i]:
            gains[i] = surrogate_gain(i, counts, row_value, k, threshold, col_ptr, col_rows,
                                      col_vals)
    return gains


# ---------------------------------------------------------------------------- packing checks


@_jit_inline
def _in_groups_of(group, candidate, member_ptr, member_groups):
    for p in range(member_ptr[candidate], member_ptr[candidate + 1]):
        if member_groups[p] == group:
            return True
    return False


@_jit_inline
def can_enter(into, out, chosen, occupancy, cost_sum, n_chosen, packing):
    """Whether adding ``into`` (after removing ``out``, −1 for a pure addition) keeps every
    packing constraint: not chosen, not forced out, its groups free, the same exactly-one
    groups as ``out`` (none for an addition), camera limit and budget."""
    member_ptr, member_groups, signature, allowed, costs, budget, max_cameras = packing
    if chosen[into] or not allowed[into]:
        return False
    if out >= 0:
        if signature[into] != signature[out]:
            return False
        if cost_sum - costs[out] + costs[into] > budget + 5e-10:
            return False
    else:
        if signature[into] != -1 or n_chosen + 1 > max_cameras:
            return False
        if cost_sum + costs[into] > budget + 5e-10:
            return False
    for p in range(member_ptr[into], member_ptr[into + 1]):
        group = member_groups[p]
        load = occupancy[group]
        if out >= 0 and _in_groups_of(group, out, member_ptr, member_groups):
            load -= 1
        if load > 0:
            return False
    return True


# ---------------------------------------------------------------------------- search state


@dataclass
class State:
    """A placement with its incremental bookkeeping, shared by swap, metropolis and annealing.

    ``chosen`` (N,) bool; ``slots`` (N,) int32: the removable (not forced-in) chosen
    candidates in ``slots[:sizes[0]]``; ``slot_of`` (N,) int32 position in ``slots`` or −1;
    ``counts`` (M,) coverage counts; ``occupancy`` (G,) int32 cameras per group; ``sizes`` int64
    [removable, chosen]; ``sums`` float64 [W, cost sum, camera-term sum].
    """

    chosen: np.ndarray
    slots: np.ndarray
    slot_of: np.ndarray
    counts: np.ndarray
    occupancy: np.ndarray
    sizes: np.ndarray
    sums: np.ndarray

    @classmethod
    def of(cls, model: CoverageModel, scoring: Scoring, placement: np.ndarray) -> State:
        """The state of ``placement`` (candidate indices; forced-in candidates are added)."""
        chosen = np.zeros(model.n_candidates, bool)
        chosen[np.asarray(placement, np.int64)] = True
        chosen |= model.forced
        indices = np.flatnonzero(chosen)
        removable = indices[~model.forced[indices]].astype(np.int32)
        slots = np.zeros(model.n_candidates, np.int32)
        slots[:removable.size] = removable
        slot_of = np.full(model.n_candidates, -1, np.int32)
        slot_of[removable] = np.arange(removable.size, dtype=np.int32)
        counts = column_counts(*model.columns, indices, model.n_targets)
        occupancy = np.zeros(model.n_groups, np.int32)
        groups = model.member_groups[np.concatenate(
            [np.arange(model.member_ptr[i], model.member_ptr[i + 1]) for i in indices]
        ).astype(np.int64)] if indices.size else np.zeros(0, np.int32)
        np.add.at(occupancy, groups, 1)
        sums = np.array([covered_value(counts, scoring.row_value, model.threshold),
                         float(model.costs[indices].sum()),
                         float(scoring.camera_term[indices].sum())])
        return cls(chosen, slots, slot_of, counts, occupancy,
                   np.array([removable.size, indices.size], np.int64), sums)

    def as_tuple(self) -> tuple:
        return (self.chosen, self.slots, self.slot_of, self.counts, self.occupancy, self.sizes,
                self.sums)

    def placement(self) -> np.ndarray:
        return np.flatnonzero(self.chosen)


@_jit_inline
def _score(covered, term_sum, scoring):
    reward, shortfall_weight, requirement = scoring[1], scoring[3], scoring[4]
    value = reward * covered - term_sum
    if shortfall_weight > 0.0 and covered < requirement:
        value -= shortfall_weight * (requirement - covered)
    return value


@_jit
def apply_move(out, into, state, gains, columns, rows, packing, scoring, threshold):
    """Carry out the move (remove ``out``, add ``into``; −1 = none) on the state; with a
    non-empty ``gains`` (N,) the exact gains are kept up to date too (swap heuristic)."""
    chosen, slots, slot_of, counts, occupancy, sizes, sums = state
    col_ptr, col_rows, col_vals = columns
    member_ptr, member_groups, costs = packing[0], packing[1], packing[4]
    row_value, camera_term = scoring[0], scoring[2]
    track = gains.size > 0
    if out >= 0:
        if track:
            sums[0] += apply_column_with_gains(out, -1.0, counts, gains, row_value, threshold,
                                               columns, rows)
        else:
            sums[0] += apply_column(out, -1.0, counts, row_value, threshold, col_ptr,
                                    col_rows, col_vals)
        sums[1] -= costs[out]
        sums[2] -= camera_term[out]
        for p in range(member_ptr[out], member_ptr[out + 1]):
            occupancy[member_groups[p]] -= 1
        position = slot_of[out]
        last = slots[sizes[0] - 1]
        slots[position] = last
        slot_of[last] = position
        slot_of[out] = -1
        sizes[0] -= 1
        sizes[1] -= 1
        chosen[out] = False
    if into >= 0:
        if track:
            sums[0] += apply_column_with_gains(into, 1.0, counts, gains, row_value, threshold,
                                               columns, rows)
        else:
            sums[0] += apply_column(into, 1.0, counts, row_value, threshold, col_ptr,
                                    col_rows, col_vals)
        sums[1] += costs[into]
        sums[2] += camera_term[into]
        for p in range(member_ptr[into], member_ptr[into + 1]):
            occupancy[member_groups[p]] += 1
        slots[sizes[0]] = into
        slot_of[into] = sizes[0]
        sizes[0] += 1
        sizes[1] += 1
        chosen[into] = True


# ---------------------------------------------------------------------------- metropolis


@_jit
def metropolis_chunk(n_moves, temperature, fixed_size, rng, state, best_slots, best, trace,
                     deltas, columns, rows, packing, scoring, threshold, nb_ptr, nb_idx):
    """Run ``n_moves`` Metropolis proposals at ``temperature`` on ``state``.

    Moves: exchange (a random removable chosen camera for a random candidate — among its
    neighbours ``nb_idx[nb_ptr[out]:nb_ptr[out+1]]`` when ``nb_ptr`` is not empty), and, unless
    ``fixed_size`` (or while below the camera limit), additions and removals. A proposal that
    breaks a packing constraint is rejected outright. Acceptance (standard Metropolis rule):
    Δ = score' − score ≥ 0 always; otherwise with probability exp(Δ / T) (never at T = 0).

    ``best_slots`` (N,) int32 / ``best`` float64 [score, n slots, found]: the best feasible
    state seen (its removable cameras; the forced-in ones are implied). ``trace`` (B, 2)
    float64 gets (move number, score) of every new best while it has room; ``best[3]``
    counts the rows written. With ``deltas`` non-empty nothing is applied: the Δ of the first
    ``deltas.size`` feasible proposals are written there instead (temperature calibration).

    Returns (proposals that kept packing, accepted moves, deltas written).
    """
    chosen, slots, counts, occupancy, sizes, sums = (state[0], state[1], state[3], state[4],
                                                     state[5], state[6])
    col_ptr, col_rows, col_vals = columns
    signature, max_cameras = packing[2], packing[6]
    row_value, camera_term, feasible_from = scoring[0], scoring[2], scoring[5]
    n_candidates = chosen.size
    dry_run = deltas.size > 0
    n_deltas = 0
    feasible_proposals = 0
    accepted = 0
    use_neighbours = nb_ptr.size > 0
    no_gains = np.zeros(0)
    for move in range(n_moves):
        u = _uniform(rng)
        if fixed_size:
            kind = 1 if (sizes[1] < max_cameras and u < 0.5) else 0
        else:
            kind = 0 if u < 0.5 else (1 if u < 0.75 else 2)  # 0 exchange, 1 add, 2 remove
        out = -1
        into = -1
        if kind != 1:
            if sizes[0] == 0:
                continue
            out = slots[_below(rng, sizes[0])]
        if kind != 2:
            if use_neighbours and out >= 0:
                degree = nb_ptr[out + 1] - nb_ptr[out]
                if degree == 0:
                    continue
                into = nb_idx[nb_ptr[out] + _below(rng, degree)]
            else:
                into = _below(rng, n_candidates)
            if not can_enter(into, out, chosen, occupancy, sums[1], sizes[1], packing):
                continue
        elif signature[out] != -1:
            continue
        feasible_proposals += 1
        # ΔW by straight passes (faster than the merge walk of move_delta, whose branches
        # mispredict): take ``out`` off the counts, read ``into`` against them, restore.
        change = 0.0
        if out >= 0:
            change = apply_column(out, -1.0, counts, row_value, threshold, col_ptr, col_rows,
                                  col_vals)
        if into >= 0:
            change += addition_delta(into, counts, row_value, threshold, col_ptr, col_rows,
                                     col_vals)
        if out >= 0:
            apply_column(out, 1.0, counts, row_value, threshold, col_ptr, col_rows, col_vals)
        term_change = (camera_term[into] if into >= 0 else 0.0) - \
            (camera_term[out] if out >= 0 else 0.0)
        before = _score(sums[0], sums[2], scoring)
        after = _score(sums[0] + change, sums[2] + term_change, scoring)
        delta = after - before
        if dry_run:
            deltas[n_deltas] = delta
            n_deltas += 1
            if n_deltas == deltas.size:
                break
            continue
        if delta < 0.0:
            if temperature <= 0.0 or _uniform(rng) >= math.exp(delta / temperature):
                continue
        accepted += 1
        apply_move(out, into, state, no_gains, columns, rows, packing, scoring, threshold)
        if sums[0] >= feasible_from and (best[2] == 0.0 or after > best[0] + 1e-9):
            best[0] = after
            best[1] = sizes[0]
            best[2] = 1.0
            best_slots[:sizes[0]] = slots[:sizes[0]]
            written = np.int64(best[3])
            if written < trace.shape[0]:
                trace[written, 0] = move
                trace[written, 1] = after
                best[3] += 1.0
    return feasible_proposals, accepted, n_deltas


# ---------------------------------------------------------------------------- swap


@_jit
def exact_gains(counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """(N,) g_i = Σ_j r_j ([c_j + a_ji ≥ thr] − [c_j ≥ thr]) for every candidate (the ΔW of
    adding it; meaningless, but consistently maintained, for chosen ones). O(nnz)."""
    n = col_ptr.size - 1
    gains = np.zeros(n)
    for i in range(n):
        total = 0.0
        for p in range(col_ptr[i], col_ptr[i + 1]):
            j = col_rows[p]
            if counts[j] < threshold and counts[j] + col_vals[p] >= threshold:
                total += row_value[j]
        gains[i] = total
    return gains


@_jit
def apply_column_with_gains(column, sign, counts, gains, row_value, threshold, columns, rows):
    """`apply_column` that also keeps the exact gains of every candidate up to date: only the
    candidates seeing a changed sample are touched (O(nnz(column) × row nnz)); returns ΔW."""
    col_ptr, col_rows, col_vals = columns
    row_ptr, row_cols, row_vals = rows
    delta = 0.0
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        before = counts[j]
        after = before + sign * col_vals[p]
        was = before >= threshold
        now = after >= threshold
        if was != now:
            delta += row_value[j] if now else -row_value[j]
        value = row_value[j]
        if value != 0.0:
            for q in range(row_ptr[j], row_ptr[j + 1]):
                a = row_vals[q]
                old_gain = (1.0 if before + a >= threshold else 0.0) - (1.0 if was else 0.0)
                new_gain = (1.0 if after + a >= threshold else 0.0) - (1.0 if now else 0.0)
                if old_gain != new_gain:
                    gains[row_cols[q]] += value * (new_gain - old_gain)
        counts[j] = after
    return delta


@_jit
def best_exchange(fixed_size, state, gains, correction, columns, rows, packing, scoring,
                  threshold, tolerance):
    """The best improving move of the 1-exchange neighbourhood (Algorithm 3).

    Exchanges (remove b, add c) for every removable chosen b and every c; additions and
    removals too unless ``fixed_size`` (additions while below the camera limit). For each b
    the gains after removing b are g_c + correction_c (``correction``: (N,) scratch), summed
    over the samples b sees — only those b's removal uncovers or brings within reach — and
    the candidates seeing them. Returns (Δ, out, into) with −1 for "none"; Δ ≤
    ``tolerance`` means no improving move (then out = into = −2).
    """
    chosen, slots, counts, occupancy, sizes, sums = (state[0], state[1], state[3], state[4],
                                                     state[5], state[6])
    col_ptr, col_rows, col_vals = columns
    row_ptr, row_cols, row_vals = rows
    signature, max_cameras = packing[2], packing[6]
    row_value, camera_term = scoring[0], scoring[2]
    n = chosen.size
    base = _score(sums[0], sums[2], scoring)
    best_delta = tolerance
    best_out = -2
    best_into = -2
    if not fixed_size or sizes[1] < max_cameras:
        for c in range(n):
            if can_enter(c, -1, chosen, occupancy, sums[1], sizes[1], packing):
                delta = _score(sums[0] + gains[c], sums[2] + camera_term[c], scoring) - base
                if delta > best_delta:
                    best_delta, best_out, best_into = delta, -1, c
    for s in range(sizes[0]):
        b = slots[s]
        loss = 0.0
        correction[:] = 0.0
        for p in range(col_ptr[b], col_ptr[b + 1]):
            j = col_rows[p]
            value = row_value[j]
            count = counts[j]
            after = count - col_vals[p]
            if value == 0.0 or after >= threshold or count + 1.0 < threshold:
                continue  # still covered without b, or out of reach of any one camera
            was = np.float64(count >= threshold)
            loss += value * was
            # Gains change from [c + a ≥ thr] − was to [c − a_b + a ≥ thr] (now = 0).
            for q in range(row_ptr[j], row_ptr[j + 1]):
                a = row_vals[q]
                correction[row_cols[q]] += value * (
                    np.float64(after + a >= threshold)
                    - np.float64(count + a >= threshold) + was)
        if not fixed_size and signature[b] == -1:
            delta = _score(sums[0] - loss, sums[2] - camera_term[b], scoring) - base
            if delta > best_delta:
                best_delta, best_out, best_into = delta, b, -1
        for c in range(n):
            if can_enter(c, b, chosen, occupancy, sums[1], sizes[1], packing):
                covered = sums[0] + gains[c] + correction[c] - loss
                delta = _score(covered, sums[2] - camera_term[b] + camera_term[c], scoring) - base
                if delta > best_delta:
                    best_delta, best_out, best_into = delta, b, c
    return best_delta, best_out, best_into


# ---------------------------------------------------------------------------- marginal


@_jit
def marginal_draws(orders, log_probability, base_counts, base_sizes, base_sums,
                   base_occupancy, forced_chosen, best_chosen, best, trace, columns, packing,
                   scoring, threshold):
    """Evaluate draws of Algorithm 4 given as candidate orders (D, N) — row d the order in
    which draw d picks cameras (`marginal_orders`: Gumbel-top-k, i.e. successive sampling
    without replacement ∝ P); skipping candidates that break a packing constraint conditions
    each pick on feasibility. Exactly-one groups get their member first, then the others fill
    the camera limit/budget; zero-probability candidates outside exactly-one groups are
    skipped. With a per-camera term the best prefix of each draw counts.

    ``base_*``: the state of the forced-in cameras; ``best_chosen`` (N,) bool and ``best``
    [score, found, trace rows] receive the best draw; ``trace`` (B, 2): (draw, score).
    Returns the number of draws that served every exactly-one group.
    """
    col_ptr, col_rows, col_vals = columns
    member_ptr, member_groups, signature, allowed, costs, budget, max_cameras = packing
    row_value, camera_term = scoring[0], scoring[2]
    n = log_probability.size
    counts = base_counts.copy()
    occupancy = base_occupancy.copy()
    chosen = np.zeros(n, np.bool_)
    picked = np.empty(n, np.int64)
    evaluated = 0
    for draw in range(orders.shape[0]):
        order = orders[draw]
        counts[:] = base_counts
        occupancy[:] = base_occupancy
        chosen[:] = forced_chosen
        n_chosen = base_sizes[1]
        covered = base_sums[0]
        cost_sum = base_sums[1]
        term_sum = base_sums[2]
        n_picked = 0
        for phase in range(2):
            for t in range(n):
                c = order[t]
                if (signature[c] != -1) != (phase == 0):
                    continue
                if phase == 1 and log_probability[c] <= -1e300:
                    continue
                if chosen[c] or not allowed[c] or n_chosen + 1 > max_cameras:
                    continue
                if cost_sum + costs[c] > budget + 5e-10:
                    continue
                free = True
                for p in range(member_ptr[c], member_ptr[c + 1]):
                    if occupancy[member_groups[p]] > 0:
                        free = False
                        break
                if not free:
                    continue
                chosen[c] = True
                for p in range(member_ptr[c], member_ptr[c + 1]):
                    occupancy[member_groups[p]] += 1
                n_chosen += 1
                cost_sum += costs[c]
                picked[n_picked] = c
                n_picked += 1
        # Evaluate every prefix (exactly-one members first, they are mandatory).
        n_mandatory = 0
        for t in range(n_picked):
            if signature[picked[t]] != -1:
                n_mandatory += 1
        best_here = -math.inf
        best_length = -1
        for t in range(n_picked):
            c = picked[t]
            covered += apply_column(c, 1.0, counts, row_value, threshold, col_ptr, col_rows,
                                    col_vals)
            term_sum += camera_term[c]
            if t + 1 >= n_mandatory:
                value = _score(covered, term_sum, scoring)
                if value > best_here - 1e-12:  # ties: the longer prefix
                    best_here = value
                    best_length = t + 1
        if n_picked == 0 or n_mandatory == 0:
            value = _score(base_sums[0], base_sums[2], scoring)
            if best_length < 0 or value > best_here + 1e-9:
                best_here = value
                best_length = 0
        if n_picked < n_mandatory:
            continue
        evaluated += 1
        if best[1] == 0.0 or best_here > best[0] + 1e-9:
            best[0] = best_here
            best[1] = 1.0
            best_chosen[:] = forced_chosen
            for t in range(best_length):
                best_chosen[picked[t]] = True
            written = np.int64(best[2])
            if written < trace.shape[0]:
                trace[written, 0] = draw
                trace[written, 1] = best_here
                best[2] += 1.0
    return evaluated


def marginal_orders(log_probability: np.ndarray, draws: int,
                    rng: np.random.Generator) -> np.ndarray:
    """(draws, N) int64: each row the order of successive draws without replacement with
    probability ∝ exp(log_probability) — the Gumbel-top-k trick (sort log p_i + Gumbel noise,
    descending); zero-probability candidates (−inf) come last, in random order."""
    keys = np.where(np.isfinite(log_probability), log_probability, -1e10) + \
        rng.gumbel(size=(draws, log_probability.size))
    return np.argsort(-keys, axis=1, kind="stable").astype(np.int64)


# ---------------------------------------------------------------------------- warm-up

_warm = False


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel on a tiny problem.

    The approximate solvers call this before their clock starts, so JIT compilation is never
    part of a measured solve (first run in a fresh environment: a few seconds; later runs
    load the cache in well under a second).
    """
    global _warm
    if _warm:
        return
    matrix = np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1], [1, 1, 1]], float)
    problem = Problem.from_coverage(matrix, "fix", k=1, cameras=2, groups=[[0, 1]])
    model = CoverageModel.of(problem)
    scoring = model.scoring(problem)
    state = State.of(model, scoring, np.array([0], np.int64))
    columns, rows, packing, score = model.columns, model.rows, model.packing, scoring.as_tuple()
    rng = new_rng(0)
    surrogate_gains(np.ones(3, bool), state.counts, scoring.row_value, model.k, model.threshold,
                    *columns)
    # Kernels the solvers also call directly from Python (each has its own dispatcher).
    surrogate_gain(1, state.counts, scoring.row_value, model.k, model.threshold, *columns)
    addition_delta(1, state.counts, scoring.row_value, model.threshold, *columns)
    counts = state.counts.copy()
    apply_column(1, 1.0, counts, scoring.row_value, model.threshold, *columns)
    covered_value(counts, scoring.row_value, model.threshold)
    move_delta(0, 2, state.counts, scoring.row_value, model.threshold, *columns)
    best_slots = np.zeros(3, np.int32)
    best = np.zeros(4)
    trace = np.zeros((4, 2))
    empty = np.zeros(0, np.int64)
    for fixed in (True, False):
        metropolis_chunk(10, 1.0, fixed, rng, state.as_tuple(), best_slots, best, trace,
                         np.zeros(0), columns, rows, packing, score, model.threshold, empty,
                         np.zeros(0, np.int32))
        metropolis_chunk(10, 1.0, fixed, rng, state.as_tuple(), best_slots, best, trace,
                         np.zeros(3), columns, rows, packing, score, model.threshold,
                         np.zeros(4, np.int64), np.zeros(2, np.int32))
    gains = exact_gains(state.counts, scoring.row_value, model.threshold, *columns)
    correction = np.zeros(3)
    for fixed in (True, False):
        best_exchange(fixed, state.as_tuple(), gains, correction, columns, rows, packing, score,
                      model.threshold, 1e-9)
    apply_move(0, 2, state.as_tuple(), gains, columns, rows, packing, score, model.threshold)
    marginal_draws(np.zeros((2, 3), np.int64), np.zeros(3), np.zeros(4), np.zeros(2, np.int64),
                   np.zeros(3), np.zeros(model.n_groups, np.int32), np.zeros(3, bool),
                   np.zeros(3, bool), np.zeros(3), trace, columns, packing, score,
                   model.threshold)
    _warm = True
