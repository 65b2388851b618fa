"""Coverage-aware presolve: every rule keeps the optimum; column dominance only for k = 1."""

from __future__ import annotations

import numpy as np
import pytest
from solver_instances import brute_force, random_coverage

from camplan.problems import Problem
from camplan.problems.presolve import column_dominators, dominated_rows, presolve
from camplan.problems.reductions import lift


def _nested(rng: np.random.Generator, targets: int, candidates: int) -> np.ndarray:
    """A 0/1 matrix where some columns are subsets of others (column dominance applies)."""
    matrix = random_coverage(rng, targets, candidates, 0.3).toarray()
    for column in range(0, candidates, 3):
        matrix[:, column] *= matrix[:, (column + 1) % candidates]
    return matrix


@pytest.mark.parametrize("seed", range(4))
def test_k1_fix_keeps_the_optimum_and_lifts_placements(seed):
    rng = np.random.default_rng(seed)
    problem = Problem.from_coverage(_nested(rng, 50, 12), "fix", cameras=3,
                                    groups=[[0, 5], [7, 8]], weights=rng.integers(1, 5, 50),
                                    budget=8.0, costs=rng.integers(1, 4, 12).astype(float))
    reduced, report = presolve(problem)
    assert report.column_dominated > 0
    assert brute_force(reduced).value == pytest.approx(brute_force(problem).value)
    best = brute_force(problem).placement
    lifted = lift(best, report.dominator)
    assert problem.is_feasible(lifted)
    assert problem.objective(lifted) >= problem.objective(best) - 1e-9


def test_partial_set_covering_keeps_the_optimum():
    rng = np.random.default_rng(7)
    problem = Problem.from_coverage(_nested(rng, 50, 12), "min", coverage=0.8,
                                    costs=rng.random(12) + 0.5)
    reduced, _ = presolve(problem)
    assert brute_force(reduced).value == pytest.approx(brute_force(problem).value)


def test_column_dominance_is_off_for_k2():
    # Candidate 0 sees a subset of candidate 1; with k = 2 the best pair needs both.
    matrix = np.array([[1, 1, 0], [1, 1, 0], [0, 1, 1]], dtype=float)
    problem = Problem.from_coverage(matrix, "fix", k=2, cameras=2)
    assert np.all(column_dominators(problem) == -1)
    assert column_dominators(problem.replace(k=1))[0] == 1
    reduced, _ = presolve(problem)
    assert brute_force(reduced).value == brute_force(problem).value == 2


@pytest.mark.parametrize("k", [1, 2])
def test_row_dominance_for_set_multicover(k):
    rng = np.random.default_rng(3 + k)
    problem = Problem.from_coverage(random_coverage(rng, 40, 12, 0.45), "min", k=k,
                                    costs=rng.integers(1, 4, 12).astype(float))
    problem = problem.drop_unreachable()
    assert dominated_rows(problem).size > 0
    reduced, report = presolve(problem)
    assert report.dominated_rows > 0
    assert brute_force(reduced).value == pytest.approx(brute_force(problem).value)
    # FIX and MIN with p keep every row
    assert dominated_rows(problem.replace(coverage=0.9)).size == 0
