"""Rounding of fractional placements and greedy repair into a feasible placement.

Used by ``lp`` (rounding its relaxation) and by ``bip``/``bip-cbc`` when a time limit leaves
the backend without an incumbent. The steps, each keeping every packing constraint (cameras,
budget, location groups, exactly-one groups, forced out, and adjacency with connectivity):

1. start from the forced-in candidates;
2. give every exactly-one group its member with the highest score;
3. scan the candidates by decreasing score (ties: lower index first) and keep those with
   score ≥ 1/2 — for FIX with a camera or budget limit, every candidate with a positive score,
   as long as the limit allows (sort by fractional value, take the top);
4. repair: while the placement misses a requirement (MIN coverage, tracking paths), add the
   candidate with the largest deficit reduction per unit cost (set-multicover greedy; with
   connectivity and no adjacent candidate helping, the first step of a shortest path towards
   the nearest one that does);
   for FIX, then add the candidate with the largest objective gain while one improves it
   (or, with k ≥ 2 and free cameras, the one bringing the most views to short samples);
5. MIN: drop chosen cameras, lowest score and highest cost first, while the placement stays
   feasible.

`best_rounding` runs this with two thresholds and without scores (pure greedy) and keeps the
best feasible result.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from camplan.problems import COVERAGE_TOLERANCE, Problem
from camplan.solvers._coverage import CoverageModel
from camplan.solvers._packing import Packing

__all__ = ["best_rounding", "deficit_gains", "objective_gains", "round_and_repair"]


class _Growing:
    """A placement grown one camera at a time: the packing rule of `_packing.Packing` (the one
    the greedy uses), plus, with connectivity, adjacency to a chosen camera."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.packing = Packing(problem, CoverageModel.of(problem))
        self.neighbours = (None if problem.connectivity is None
                           else np.zeros(problem.n_candidates))

    @property
    def mask(self) -> np.ndarray:
        return self.packing.chosen

    def can_add(self, candidate: int) -> bool:
        return self.packing.is_eligible(candidate) and (
            self.neighbours is None or not self.packing.n_chosen or self.neighbours[candidate] > 0)

    def addable(self) -> np.ndarray:
        """(N,) boolean version of `can_add` (vectorized)."""
        allowed = self.packing.eligible_mask()
        if self.neighbours is not None and self.packing.n_chosen:
            allowed &= self.neighbours > 0
        return allowed

    def add(self, candidate: int) -> None:
        self.packing.add(candidate)
        if self.neighbours is not None:
            self.neighbours += self.problem.connectivity.adjacency[:, candidate].toarray().ravel()


def objective_gains(problem: Problem, mask: np.ndarray) -> np.ndarray:
    """(N,) improvement from adding each candidate alone to the placement (0 if chosen).

    FIX: the exact objective change — the weight of the samples that reach k views, − σ,
    plus the localization change. MIN: `deficit_gains` with ρ' = 1 when every sample must be
    seen (coverage None) and ρ' = ρ otherwise: the set-multicover greedy score, to be
    divided by cost.
    """
    if problem.sense == "min":
        return deficit_gains(problem, mask, None if problem.coverage is None else problem.weights)
    gain = _view_gains(problem, mask, problem.weights, complete_only=True) - problem.penalty
    if problem.localization is not None:
        gain = gain + problem.localization.weight * problem.localization.gains(mask)
    gain[mask] = 0.0
    return gain

def deficit_gains(problem: Problem, mask: np.ndarray,
                  row_values: np.ndarray | None = None) -> np.ndarray:
    """(N,) Σ_j r_j min(a_ji, k − count_j)⁺: how much adding each candidate reduces the
    (row-valued) shortfall of views. ``row_values`` r: (M,), default 1. With stereo the
    views are the stereo pairs the candidate completes with chosen cameras."""
    values = np.ones(problem.n_targets) if row_values is None else np.asarray(row_values, float)
    gain = _view_gains(problem, mask, values, complete_only=False)
    gain[mask] = 0.0
    return gain

def _view_gains(problem: Problem, mask: np.ndarray, row_values: np.ndarray,
                complete_only: bool) -> np.ndarray:
    """Σ over short samples of r_j · (1 if the new views reach k, when complete_only;
    else min(new views, deficit)), for every candidate; vectorized over non-zeros."""
    deficit = np.maximum(problem.k - problem.coverage_counts(mask), 0.0)
    deficit[deficit < COVERAGE_TOLERANCE] = 0.0
    short = np.flatnonzero((deficit > 0) & (row_values != 0))
    if problem.stereo is None:
        new_views = problem.matrix[short].tocoo()
    else:
        pairs, pair_matrix = problem.stereo_pairs
        first, second = pairs[:, 0], pairs[:, 1]
        # Adding i completes every pair whose other end is already chosen.
        completes = np.where(mask[first] & ~mask[second], second,
                             np.where(mask[second] & ~mask[first], first, -1))
        useful = np.flatnonzero(completes >= 0)
        to_candidate = sp.csr_matrix(
            (np.ones(useful.size), (np.arange(useful.size), completes[useful])),
            shape=(useful.size, problem.n_candidates))
        new_views = (pair_matrix[short][:, useful] @ to_candidate).tocoo()
    rows = short[new_views.row]
    if complete_only:
        value = np.where(new_views.data >= deficit[rows] - COVERAGE_TOLERANCE,
                         row_values[rows], 0.0)
    else:
        value = row_values[rows] * np.minimum(new_views.data, deficit[rows])
    return np.bincount(new_views.col, weights=value, minlength=problem.n_candidates)


def _requirement_rows(problem: Problem, mask: np.ndarray) -> np.ndarray | None:
    """(M,) row values whose deficit must still be removed, or None when requirements hold."""
    covered = problem.covered(mask)
    values = np.zeros(problem.n_targets)
    if problem.sense == "min":
        if problem.coverage is None:
            values[~covered] = 1.0
        else:
            total = problem.weights.sum()
            if problem.weights @ covered < problem.coverage * total - 1e-9:
                values = problem.weights * ~covered
    if problem.tracking is not None:
        broken = problem.tracking.violated(covered)
        if broken.size:
            on_broken = np.asarray(problem.tracking.paths[broken].sum(axis=0)).ravel() > 0
            # Tracking shortfalls come first: they make the placement infeasible in any sense.
            values = values + (on_broken & ~covered) * (1.0 + values.max(initial=0.0))
    return values if values.any() else None


def round_and_repair(problem: Problem, scores: np.ndarray | None = None,
                     threshold: float | None = None) -> np.ndarray:
    """A placement (sorted candidate indices) from fractional ``scores`` (N,) in [0, 1].

    See the module docstring for the steps. ``scores=None`` means all zero (pure greedy);
    ``threshold`` overrides the score a candidate needs in step 3. The result satisfies every
    constraint whenever the greedy steps find a way; `Problem.is_feasible` says otherwise.
    """
    n = problem.n_candidates
    scores = np.zeros(n) if scores is None else np.clip(np.asarray(scores, float), 0.0, 1.0)
    order = np.argsort(-scores, kind="stable")
    packing = _Growing(problem)
    for candidate in problem.forced_in:
        packing.add(int(candidate))

    # 2. exactly-one groups: their best-scored member that still fits.
    exactly_one = problem.exactly_one
    for group in range(exactly_one.shape[0]):
        members = exactly_one.indices[exactly_one.indptr[group]:exactly_one.indptr[group + 1]]
        if packing.mask[members].any():
            continue
        for candidate in members[np.argsort(-scores[members], kind="stable")]:
            if packing.can_add(int(candidate)):
                packing.add(int(candidate))
                break

    # 3. rounding by decreasing score; with connectivity repeat until nothing joins, because a
    #    candidate may become adjacent only after a later one was added.
    limited = problem.sense == "fix" and (problem.cameras is not None or problem.budget is not None)
    if threshold is None:
        threshold = 1e-6 if limited else 0.5
    threshold -= 1e-9
    candidates = order[scores[order] >= threshold]
    changed = True
    while changed:
        changed = False
        for candidate in candidates:
            if packing.mask[candidate] or not packing.can_add(int(candidate)):
                continue
            if problem.sense == "min" and _requirement_rows(problem, packing.mask) is None:
                break
            packing.add(int(candidate))
            changed = problem.connectivity is not None

    # 4. greedy repair of requirements, then (FIX) greedy improvement.
    while (rows := _requirement_rows(problem, packing.mask)) is not None:
        addable = packing.addable()
        useful = deficit_gains(problem, packing.mask, rows)
        gain = useful * addable
        if problem.stereo is not None and not np.any(gain > 0):
            gain = _stereo_potential(problem, packing.mask, rows) * addable
        if not np.any(gain > 1e-12):
            step = _bridge(packing, useful > 1e-12)
            if step is None:
                break
            packing.add(step)
            continue
        per_cost = np.where(problem.costs > 0, gain / np.maximum(problem.costs, 1e-300), np.inf)
        per_cost[gain <= 1e-12] = -np.inf
        packing.add(int(np.argmax(per_cost)))
    if problem.sense == "fix":
        _greedy_fill(problem, packing)

    mask = packing.mask.copy()
    # 5. MIN: prune redundant cameras, lowest score first, then highest cost.
    if problem.sense == "min" and problem.is_feasible(mask):
        forced = np.zeros(n, bool)
        forced[problem.forced_in] = True
        chosen = np.flatnonzero(mask & ~forced)
        for candidate in chosen[np.lexsort((-problem.costs[chosen], scores[chosen]))]:
            mask[candidate] = False
            if not problem.is_feasible(mask):
                mask[candidate] = True
    return np.flatnonzero(mask)


def _bridge(packing: _Growing, useful: np.ndarray) -> int | None:
    """With connectivity, when no addable candidate helps: the first candidate on a shortest
    path (over the adjacency, through candidates the packing allows) from the chosen cameras
    to the nearest useful candidate, or None when no useful candidate can be reached."""
    if packing.neighbours is None or not packing.packing.n_chosen:
        return None
    adjacency = packing.problem.connectivity.adjacency.tocsr()
    passable = packing.packing.eligible_mask()
    first_step = {int(c): int(c) for c in np.flatnonzero(packing.addable())}
    frontier = list(first_step)
    while frontier:
        for node in frontier:
            if useful[node]:
                return first_step[node]
        following = []
        for node in frontier:
            for other in adjacency.indices[adjacency.indptr[node]:adjacency.indptr[node + 1]]:
                other = int(other)
                if other not in first_step and passable[other]:
                    first_step[other] = first_step[node]
                    following.append(other)
        frontier = following
    return None


def _greedy_fill(problem: Problem, packing: _Growing) -> None:
    """FIX: add the candidate with the best objective gain while one is positive. With k ≥ 2
    a single camera rarely completes a sample, so when no gain is positive and extra cameras
    cost nothing (σ = 0, no localization term), the candidate bringing the most weighted
    views to short samples is added instead (multi-cover greedy, Algorithm 2)."""
    free_cameras = problem.penalty == 0 and problem.localization is None
    while True:
        addable = packing.addable()
        if not addable.any():
            return
        gain = objective_gains(problem, packing.mask)
        progress = deficit_gains(problem, packing.mask, problem.weights)
        scale = max(float(progress.max(initial=0.0)), 1.0)
        # Gain first; progress towards k views only breaks ties.
        score = np.where(addable, gain + 1e-6 * progress / scale, -np.inf)
        best = int(np.argmax(score))
        if gain[best] <= 1e-12:
            if not free_cameras:
                return
            score = np.where(addable, progress, -np.inf)
            best = int(np.argmax(score))
            if progress[best] <= 1e-12:
                return
        packing.add(best)


def best_rounding(problem: Problem, scores: np.ndarray | None) -> np.ndarray:
    """The best feasible placement among rounding variants of ``scores``: the rounding of
    `round_and_repair`, the same with the threshold 1/2 (only near-integral candidates kept
    before the greedy steps), and the pure greedy placement (no scores). FIX keeps the highest
    objective, MIN the lowest; infeasible variants lose to feasible ones."""
    variants = [round_and_repair(problem, scores)]
    if scores is not None:
        if problem.sense == "fix":
            variants.append(round_and_repair(problem, scores, threshold=0.5))
        variants.append(round_and_repair(problem, None))
    best, best_key = variants[0], None
    for placement in variants:
        feasible = bool(problem.is_feasible(placement))
        value = problem.objective(placement)
        key = (feasible, value if problem.sense == "fix" else -value)
        if best_key is None or key > best_key:
            best, best_key = placement, key
    return best


def _stereo_potential(problem: Problem, mask: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """With stereo and no single addition helping: how many short samples each candidate's
    pairs could see, so that the greedy starts a new pair."""
    pairs, pair_matrix = problem.stereo_pairs
    per_pair = rows @ pair_matrix
    return (np.bincount(pairs[:, 0], weights=per_pair, minlength=problem.n_candidates)
            + np.bincount(pairs[:, 1], weights=per_pair, minlength=problem.n_candidates)) * ~mask
