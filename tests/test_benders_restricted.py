"""bip-benders' restricted-master heuristic: the restricted problem, its report, the trace."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from solver_instances import all_masks, brute_force, random_coverage

from camplan.problems import Problem
from camplan.solvers import solve
from camplan.solvers._benders_heuristic import restricted_problem

pytest.importorskip("pyscipopt")


def _problem(seed: int, sense: str = "fix") -> Problem:
    rng = np.random.default_rng(seed)
    options = dict(groups=np.repeat(np.arange(5), 2), costs=rng.integers(1, 4, 10).astype(float),
                   forced_in=[0], forced_out=[3], weights=rng.integers(1, 9, 50))
    if sense == "fix":
        return Problem.from_coverage(random_coverage(rng, 50, 10, 0.2), "fix", cameras=3,
                                     budget=6.0, penalty=0.5, exactly_one=[[4, 6, 8]], **options)
    return Problem.from_coverage(random_coverage(rng, 50, 10, 0.2), "min", coverage=0.7,
                                 **options)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), sense=st.sampled_from(["fix", "min"]),
       pick=st.integers(0, 2**10 - 1))
def test_restricted_problem_is_the_full_one_on_the_kept_candidates(seed, sense, pick):
    problem = _problem(seed, sense)
    member = ((pick >> np.arange(10)) & 1).astype(bool)
    member[problem.forced_in] = True
    if not member[[4, 6, 8]].any():  # the exactly-one group needs a member
        member[4 + 2 * (pick % 3)] = True
    keep = np.flatnonzero(member)
    sub = restricted_problem(problem, keep)
    assert sub.n_candidates == keep.size and sub.n_targets == problem.n_targets
    for mask in all_masks(keep.size):
        placement = np.flatnonzero(mask)
        feasible = bool(sub.is_feasible(placement))
        assert feasible == bool(problem.is_feasible(keep[placement]))
        if feasible:
            assert sub.objective(placement) == pytest.approx(problem.objective(keep[placement]))
    # The same optimum as the full problem with every other candidate forced out.
    others = np.setdiff1d(np.arange(10), keep)
    narrowed = problem.replace(forced_out=np.union1d(problem.forced_out, others))
    assert brute_force(sub).value == pytest.approx(brute_force(narrowed).value)


def test_restricted_problem_needs_forced_in_and_exactly_one_candidates():
    with pytest.raises(ValueError, match="forced-in"):
        restricted_problem(_problem(1), np.array([1, 2, 4]))
    with pytest.raises(ValueError, match="exactly-one"):
        restricted_problem(_problem(1), np.array([0, 1, 2]))


def _hall_like(seed: int) -> Problem:
    rng = np.random.default_rng(seed)
    return Problem.from_coverage(random_coverage(rng, 1500, 60, 0.05), "fix", cameras=6,
                                 groups=np.repeat(np.arange(30), 2),
                                 weights=rng.integers(1, 5, 1500))


@pytest.mark.parametrize("seed", [3, 4])
def test_the_heuristic_reports_a_placement_the_answer_is_at_least(seed):
    problem = _hall_like(seed)
    result = solve(problem, "bip-benders", gap=0.0, warm_start="greedy")
    exact = solve(problem, "bip", gap=0.0)
    report = result.info["restricted"]
    assert report is not None and isinstance(report["taken"], bool)
    assert problem.cameras <= report["candidates"] <= problem.n_candidates
    assert report["bound"] >= report["objective"] - 1e-9
    # The restricted optimum is a feasible value of the full problem: at most the optimum,
    # at least the greedy start it was given.
    assert result.info["warm_start_objective"] - 1e-9 <= report["objective"]
    assert report["objective"] <= exact.objective + 1e-9
    assert result.status == exact.status == "optimal"
    assert result.objective == pytest.approx(exact.objective)
    off = solve(problem, "bip-benders", gap=0.0, warm_start="greedy", restricted_share=0.0)
    assert off.info["restricted"] is None and off.objective == pytest.approx(exact.objective)


@pytest.mark.parametrize("seed", [6, 8, 9])
def test_the_trace_holds_the_values_of_the_solutions_found(seed):
    # Every BESTSOLFOUND event is an improvement on the warm start (which is set before the
    # search and not traced): the traced incumbents rise strictly, all above the start.
    rng = np.random.default_rng(seed)
    problem = Problem.from_coverage(random_coverage(rng, 400, 40, 0.08), "fix", cameras=5,
                                    weights=rng.integers(1, 5, 400))
    result = solve(problem, "bip-benders", gap=0.0, warm_start="greedy", restricted_share=0.0)
    values = [objective for _, objective, _ in result.trace[:-1]]
    assert values, "SCIP improves on greedy on these instances: the trace must show it"
    assert values[0] > result.info["warm_start_objective"] + 1e-9
    assert all(b > a for a, b in itertools.pairwise(values))
    assert result.trace[-1][1] == pytest.approx(result.objective)


def test_restricted_share_is_checked():
    with pytest.raises(ValueError, match="restricted_share"):
        solve(_hall_like(3), "bip-benders", restricted_share=1.0)
