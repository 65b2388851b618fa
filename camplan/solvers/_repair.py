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
   candidate with the largest deficit reduction per unit cost (set-multicover greedy);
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

from camplan.problems import Problem

__all__ = ["best_rounding", "round_and_repair"]


class _Packing:
    """Incremental bookkeeping of the packing constraints while candidates are added one at a
    time (O(groups of one candidate) per step instead of re-evaluating the whole placement)."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.mask = np.zeros(problem.n_candidates, bool)
        self.membership = sp.vstack([problem.groups, problem.exactly_one]).tocsc()
        self.load = np.zeros(self.membership.shape[0])
        self.cost = 0.0
        self.neighbours = (None if problem.connectivity is None
                           else np.zeros(problem.n_candidates))
        self.forbidden = np.zeros(problem.n_candidates, bool)
        self.forbidden[problem.forced_out] = True

    def groups_of(self, candidate: int) -> np.ndarray:
        start, end = self.membership.indptr[candidate], self.membership.indptr[candidate + 1]
        return self.membership.indices[start:end]

    def can_add(self, candidate: int) -> bool:
        problem = self.problem
        if self.mask[candidate] or self.forbidden[candidate]:
            return False
        if problem.cameras is not None and self.mask.sum() >= problem.cameras:
            return False
        if problem.budget is not None and \
                self.cost + problem.costs[candidate] > problem.budget + 1e-9:
            return False
        if np.any(self.load[self.groups_of(candidate)] >= 1):
            return False
        return self.neighbours is None or not self.mask.any() or self.neighbours[candidate] > 0

    def addable(self) -> np.ndarray:
        """(N,) boolean version of `can_add` (vectorized)."""
        return self.problem.addable(self.mask)

    def add(self, candidate: int) -> None:
        self.mask[candidate] = True
        self.load[self.groups_of(candidate)] += 1
        self.cost += self.problem.costs[candidate]
        if self.neighbours is not None:
            self.neighbours += self.problem.connectivity.adjacency[:, candidate].toarray().ravel()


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
    packing = _Packing(problem)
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
        gain = problem.deficit_gains(packing.mask, rows) * addable
        if problem.stereo is not None and not np.any(gain > 0):
            gain = _stereo_potential(problem, packing.mask, rows) * addable
        if not np.any(gain > 1e-12):
            break
        per_cost = np.where(problem.costs > 0, gain / np.maximum(problem.costs, 1e-300), np.inf)
        per_cost[gain <= 1e-12] = -np.inf
        packing.add(int(np.argmax(per_cost)))
    if problem.sense == "fix":
        _greedy_fill(problem, packing)

    mask = packing.mask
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


def _greedy_fill(problem: Problem, packing: _Packing) -> None:
    """FIX: add the candidate with the best objective gain while one is positive. With k ≥ 2
    a single camera rarely completes a sample, so when no gain is positive and extra cameras
    cost nothing (σ = 0, no localization term), the candidate bringing the most weighted
    views to short samples is added instead (multi-cover greedy, Algorithm 2)."""
    free_cameras = problem.penalty == 0 and problem.localization is None
    while True:
        addable = packing.addable()
        if not addable.any():
            return
        gain = problem.gains(packing.mask)
        progress = problem.deficit_gains(packing.mask, problem.weights)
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
