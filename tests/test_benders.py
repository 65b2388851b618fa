"""bip-benders: the Benders cut kernel, optimality against brute force, its limits."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from solver_instances import brute_force, random_coverage

from camplan import interrupt
from camplan.problems import Problem
from camplan.solvers import UnsupportedProblemError, solve
from camplan.solvers._benders_cuts import CoverageBlocks

pytest.importorskip("pyscipopt")


def _problems():
    rng = np.random.default_rng(31)
    yield "cameras+groups+weights", Problem.from_coverage(
        random_coverage(rng, 60, 12, 0.2), "fix", cameras=3,
        groups=np.repeat(np.arange(6), 2), weights=rng.integers(1, 9, 60))
    yield "budget+costs+forced", Problem.from_coverage(
        random_coverage(rng, 60, 12, 0.2), "fix", budget=5.0,
        costs=rng.integers(1, 4, 12).astype(float), forced_in=[0], forced_out=[5])
    yield "penalty+exactly-one", Problem.from_coverage(
        random_coverage(rng, 60, 12, 0.25), "fix", penalty=3.5, exactly_one=[[1, 2, 3]],
        weights=rng.random(60) + 0.5)
    yield "partial set covering", Problem.from_coverage(
        random_coverage(rng, 60, 12, 0.2), "min", coverage=0.85,
        costs=rng.random(12) + 0.5, weights=rng.random(60))


@pytest.mark.parametrize("name,problem", list(_problems()), ids=[n for n, _ in _problems()])
@pytest.mark.parametrize("blocks", [1, 7])
def test_proves_the_brute_force_optimum(name, problem, blocks):
    result = solve(problem, "bip-benders", gap=0.0, blocks=blocks)
    best = brute_force(problem).value
    assert result.status == "optimal"
    assert result.objective == pytest.approx(best, abs=1e-6)
    assert result.bound == pytest.approx(best, abs=1e-6)
    assert problem.is_feasible(result.chosen)


def test_cuts_are_valid_everywhere_and_tight_at_integer_points():
    rng = np.random.default_rng(2)
    matrix = random_coverage(rng, 300, 25, 0.1)
    weights = rng.random(300)
    blocks = CoverageBlocks(matrix, weights, 9)
    for _ in range(20):
        at = rng.random(25) * (rng.random(25) < 0.5)
        constants, coefficients = blocks.cuts(at)
        assert constants + coefficients @ at == pytest.approx(blocks.values(at))
        for _ in range(10):  # a supporting hyperplane: above f_B at every other point
            other = rng.integers(0, 2, 25).astype(float) if rng.random() < 0.5 else rng.random(25)
            assert np.all(constants + coefficients @ other >= blocks.values(other) - 1e-9)
    integer = (rng.random(25) < 0.3).astype(float)
    exact = np.bincount(blocks.label, weights=weights * (matrix @ integer >= 1), minlength=9)
    assert blocks.values(integer) == pytest.approx(exact)
    assert blocks.block_weight.sum() == pytest.approx(weights.sum())


def test_cuts_of_some_blocks_are_those_rows_of_all_cuts():
    rng = np.random.default_rng(4)
    matrix = random_coverage(rng, 400, 30, 0.1)
    blocks = CoverageBlocks(matrix, rng.random(400), 11)
    at = rng.random(30) * 0.4
    constants, coefficients = blocks.cuts(at)
    which = np.array([7, 0, 3, 10])
    some_constants, some = blocks.cuts(at, which)
    assert some.shape == (4, 30)
    assert some_constants == pytest.approx(constants[which])
    assert some.toarray() == pytest.approx(coefficients[which].toarray())
    assert some_constants + some @ at == pytest.approx(blocks.values(at)[which])


def test_unsupported_problems_are_refused():
    rng = np.random.default_rng(3)
    matrix = random_coverage(rng, 30, 8, 0.3)
    for problem in (Problem.from_coverage(matrix, "fix", k=2, cameras=3),
                    Problem.from_coverage(matrix, "min"),
                    Problem.from_coverage(matrix.multiply(0.5), "fix", cameras=2)):
        with pytest.raises(UnsupportedProblemError):
            solve(problem, "bip-benders")


def _harder() -> Problem:
    rng = np.random.default_rng(5)
    return Problem.from_coverage(random_coverage(rng, 3000, 150, 0.03), "fix", cameras=12,
                                 groups=np.repeat(np.arange(75), 2))


def test_a_time_limit_returns_the_incumbent_with_bound_and_gap():
    problem = _harder()
    result = solve(problem, "bip-benders", time_limit=0.3, warm_start="greedy")
    assert result.status in ("time_limit", "optimal")
    assert result.has_placement and problem.is_feasible(result.chosen)
    assert result.bound is not None and result.bound >= result.objective - 1e-9
    assert result.gap is not None


def test_warm_start_is_the_first_incumbent():
    problem = _harder()
    start = solve(problem, "greedy")
    result = solve(problem, "bip-benders", time_limit=0.3, warm_start=start.chosen)
    assert result.info["warm_start_objective"] == start.objective
    assert result.objective >= start.objective


def test_a_stop_request_interrupts_scip():
    problem = _harder()
    interrupt.request()
    try:
        result = solve(problem, "bip-benders", warm_start="greedy")
    finally:
        interrupt.clear()
    assert result.info["native_status"] == "userinterrupt"
    assert result.status == "interrupted" and result.message == "stopped on request (Ctrl-C)"
    assert result.has_placement


def test_same_optimum_as_bip_on_a_larger_instance():
    rng = np.random.default_rng(8)
    problem = Problem.from_coverage(random_coverage(rng, 600, 20, 0.08), "fix", cameras=3)
    ours = solve(problem, "bip-benders", gap=0.0)
    theirs = solve(problem, "bip", gap=0.0)
    assert ours.status == theirs.status == "optimal"
    assert ours.objective == pytest.approx(theirs.objective)


def test_blocks_follow_the_first_candidate_of_each_row():
    # Rows seen first by candidates 0-1, then 2-3, then 4-5, interleaved in the input order.
    matrix = np.zeros((12, 6))
    for row in range(12):
        first = 2 * (row % 3)
        matrix[row, [first, first + 1]] = 1.0
    blocks = CoverageBlocks(sp.csr_matrix(matrix), np.ones(12), 3)
    assert sorted(np.bincount(blocks.label)) == [4, 4, 4]
    for block in range(3):
        seen = np.flatnonzero(matrix[blocks.label == block].any(axis=0))
        assert seen.size == 2  # one block, one stretch of candidates: a sparse cut
    _, cuts = blocks.cuts(np.zeros(6))
    assert cuts.nnz == 6


def test_a_named_warm_start_runs_first():
    problem = _harder()
    swap = solve(problem, "swap", time_limit=0.2, seed=1)
    result = solve(problem, "bip-benders", time_limit=1.0, warm_start="swap", seed=1)
    assert result.info["warm_start_objective"] is not None
    assert result.objective >= result.info["warm_start_objective"] - 1e-9
    assert swap.objective is not None
    with pytest.raises(ValueError, match="warm_start"):
        solve(problem, "bip-benders", warm_start="no-such-solver")
