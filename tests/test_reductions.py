"""Dominated-candidate reduction (`camplan.problems.reductions`) and the bip levers built on it:
exact on brute-forced instances, and the warm start from a named heuristic."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from solver_instances import INSTANCES, brute_force, instance

from camplan import solvers
from camplan.problems import (
    Problem,
    Tracking,
    dominated_candidates,
    dominators,
    without_dominated,
)
from camplan.problems.reductions import BLIND, lift


def yaw_like(seed: int, sense: str = "fix", k: int = 2, fractional: bool = False,
             **options) -> Problem:
    """Four locations of three 'yaws'; inside a location some yaws see a subset of another's
    samples (dominated), one sees nothing, two are identical."""
    rng = np.random.default_rng(seed)
    base = (rng.random((30, 12)) < 0.35).astype(float)
    base[:, 1] = base[:, 0] * (rng.random(30) < 0.6)  # 1 ⊆ 0
    base[:, 4] = base[:, 3]  # identical
    base[:, 8] = 0.0  # blind
    if fractional:
        base *= np.where(rng.random((30, 12)) < 0.3, 0.5, 1.0)
        base[:, 1] = np.minimum(base[:, 1], base[:, 0])
        base[:, 4] = base[:, 3]
    groups = np.repeat(np.arange(4), 3)
    problem = Problem.from_coverage(base, sense, k=k, groups=groups, **options)
    return problem.drop_unreachable() if sense == "min" else problem


CASES = {
    "fix-k2": lambda: yaw_like(1, cameras=3),
    "fix-k1-weights": lambda: yaw_like(2, k=1, cameras=2, weights=np.arange(30) % 4 + 1.0),
    "fix-penalty": lambda: yaw_like(3, k=1, penalty=1.5),
    "fix-budget-costs": lambda: yaw_like(4, k=1, budget=4.0,
                                         costs=np.tile([1.0, 2.0, 1.0], 4)),
    "fix-fractional": lambda: yaw_like(5, k=1, cameras=2, fractional=True),
    "fix-forced": lambda: yaw_like(6, cameras=3, forced_in=[1], forced_out=[0]),
    "fix-tracking": lambda: yaw_like(9, k=1, cameras=3,
                                     tracking=Tracking([np.arange(6)], 0.5, n_samples=30)),
    "min-k1-costs": lambda: yaw_like(32, "min", k=1, costs=np.tile([3.0, 1.0, 2.0], 4)),
    "min-coverage": lambda: yaw_like(8, "min", k=1, coverage=0.7),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_forcing_out_dominated_candidates_keeps_the_optimum(name):
    problem = CASES[name]()
    reduced, dominator = without_dominated(problem)
    assert np.count_nonzero(dominator != -1) > 0, "the instance was built to have some"
    assert brute_force(problem).value is not None
    assert brute_force(reduced).value == pytest.approx(brute_force(problem).value)
    # Every placement of the original lifts to one at least as good of the reduced problem.
    best = brute_force(problem).placement
    lifted = lift(np.flatnonzero(problem.mask(best)), dominator)
    assert problem.is_feasible(best)
    assert reduced.is_feasible(lifted)
    better = (lambda a, b: a >= b - 1e-9) if problem.sense == "fix" else \
        (lambda a, b: a <= b + 1e-9)
    assert better(reduced.objective(lifted), problem.objective(best))


@pytest.mark.parametrize("name", sorted(INSTANCES))
def test_the_reduction_is_exact_on_the_shared_instances(name):
    problem = instance(name)
    if name == "min-infeasible":
        pytest.skip("infeasible on purpose")
    reduced, _ = without_dominated(problem)
    assert brute_force(reduced).value == pytest.approx(brute_force(problem).value)


def test_what_is_dominated():
    problem = yaw_like(1, cameras=3)
    dominator = dominators(problem)
    assert dominator[1] == 0  # subset of a sibling
    assert dominator[4] == 3 and dominator[3] == -1  # identical: the lower index survives
    assert dominator[8] == BLIND
    assert np.all(dominator[dominator >= 0] // 3 == np.flatnonzero(dominator >= 0) // 3), \
        "only candidates of the same location dominate each other"
    np.testing.assert_array_equal(dominated_candidates(problem), np.flatnonzero(dominator != -1))


def test_costs_forced_candidates_and_other_locations_block_domination():
    matrix = np.array([[1, 1, 1, 0], [0, 1, 1, 1], [1, 1, 1, 0]], float)
    # 0 ⊆ 1 = 2 (identical), 3 ⊆ 1; 3 sits at another location than 1 and 2.
    fix = Problem.from_coverage(matrix, "fix", cameras=2, groups=[0, 0, 0, 1])
    assert dominators(fix).tolist() == [1, -1, 1, -1]
    # MIN: a dearer superset does not dominate.
    costly = Problem.from_coverage(matrix, "min", costs=[1, 5, 5, 1], groups=[0, 0, 0, 1])
    assert dominators(costly).tolist() == [-1, -1, 1, -1]
    # Forced in stays; a forced-out superset dominates nobody.
    forced = fix.replace(forced_in=[0], forced_out=[1])
    assert dominators(forced).tolist() == [-1, -1, -1, -1]
    # Without location groups nothing is swapped (two ungrouped cameras can both be chosen).
    assert dominators(Problem.from_coverage(matrix, "fix", cameras=2)).tolist() == [-1] * 4
    # Families that look at the candidates themselves switch the reduction off.
    exact = Problem.from_coverage(matrix, "fix", cameras=2, groups=[0, 0, 0, 1],
                                  exactly_one=[[0, 3]])
    assert dominated_candidates(exact).size == 0


@pytest.mark.parametrize("solver", ["bip", "bip-cbc"])
def test_bip_reduces_and_warm_starts_from_a_named_heuristic(solver):
    problem = yaw_like(1, cameras=3)
    best = brute_force(problem).value
    plain = solvers.solve(problem, solver=solver, **({"reduce": False} if solver == "bip"
                                                    else {}))
    assert plain.objective == pytest.approx(best)
    for warm_start in ("greedy", "lp"):
        result = solvers.solve(problem, solver=solver, warm_start=warm_start, time_limit=10)
        assert result.status == "optimal" and result.objective == pytest.approx(best)
    with pytest.raises(ValueError, match=r"warm_start must be .*lp"):
        solvers.solve(problem, solver=solver, warm_start="no-such-solver")


def test_bip_reports_the_reduction_and_the_warm_start():
    problem = yaw_like(1, cameras=3)
    result = solvers.solve(problem, "bip", warm_start="greedy")
    assert result.info["dominated_candidates"] == dominated_candidates(problem).size > 0
    assert result.info["warm_start_objective"] <= result.objective
    off = solvers.solve(problem, "bip", reduce=False)
    assert off.info["dominated_candidates"] == 0
    assert off.objective == pytest.approx(result.objective)
    # A warm start that uses a dominated candidate is lifted to its dominator.
    lifted = solvers.solve(problem, "bip", warm_start=[1, 4, 8])
    assert lifted.objective == pytest.approx(result.objective)
    with pytest.raises(ValueError, match="heuristic_share"):
        solvers.solve(problem, "bip", heuristic_share=1.5)


def test_bip_matches_brute_force_with_and_without_the_reduction_on_random_groups():
    rng = np.random.default_rng(30)
    for trial in range(6):
        dense = (rng.random((25, 12)) < 0.3).astype(float)
        dense[:, 2 * trial % 12] = 0.0
        matrix = sp.csr_matrix(dense)
        problem = Problem.from_coverage(matrix, "fix", k=1 + trial % 2, cameras=3,
                                        groups=np.repeat(np.arange(4), 3))
        best = brute_force(problem).value
        assert solvers.solve(problem, "bip").objective == pytest.approx(best)
        assert solvers.solve(problem, "bip", reduce=False).objective == pytest.approx(best)
