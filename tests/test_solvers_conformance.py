"""Conformance: every registered solver, on the shared small instances.

Parametrized over `camplan.solvers.registered()`, so a solver added later (greedy, swap,
metropolis, annealing, sdp ...) is tested as soon as it registers. Solvers declare what they
support; unsupported sense/feature combinations are skipped with the solver's own reason.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from solver_instances import INSTANCES, brute_force, hard_instance, instance

from camplan import solvers
from camplan.solvers import STATUSES, SolveResult

SOLVERS = solvers.registered()
TIME_LIMIT = 0.5
#: Wall-clock slack over the time limit: process start of a backend (CBC is a subprocess),
#: reading its answer, evaluating the placement.
TIME_SLACK = 0.75


@functools.cache
def optimum(name: str):
    return brute_force(instance(name))


@functools.cache
def solved(solver: str, name: str) -> SolveResult:
    problem = instance(name)
    supported, reason = solvers.get_solver(solver).supports(problem)
    if not supported:
        pytest.skip(reason)
    return solvers.solve(problem, solver=solver, seed=0)


def capabilities(solver: str):
    return solvers.get_solver(solver).capabilities


def tolerance(value: float) -> float:
    # bip/bip-cbc stop at a relative gap of 1e-4 by default.
    return 1e-4 * max(1.0, abs(value)) + 1e-9


def test_the_builtin_solvers_are_registered():
    assert {"bip", "bip-cbc", "lp"} <= set(SOLVERS)


@pytest.mark.parametrize("name", sorted(INSTANCES))
@pytest.mark.parametrize("solver", SOLVERS)
def test_result_is_well_formed(solver, name):
    result = solved(solver, name)
    assert result.solver == solver
    assert result.status in STATUSES
    assert result.chosen.dtype == np.int64
    assert np.all(np.diff(result.chosen) > 0), "chosen must be sorted and unique"
    assert result.selected is result.chosen
    assert result.seconds >= 0
    for row in result.trace:
        assert len(row) == 3
    assert result.trace_array().shape == (len(result.trace), 3)


@pytest.mark.parametrize("name", sorted(INSTANCES))
@pytest.mark.parametrize("solver", SOLVERS)
def test_placement_is_feasible_and_objective_is_exact(solver, name):
    problem, result = instance(name), solved(solver, name)
    if optimum(name).value is None:
        assert result.objective is None
        if capabilities(solver).exact:
            assert result.status == "infeasible"
        else:
            assert result.status in ("infeasible", "error", "time_limit", "feasible")
        return
    if capabilities(solver).exact:
        assert result.has_placement, result.message
    if result.has_placement:
        assert problem.is_feasible(result.chosen), problem.is_feasible(result.chosen)
        assert result.objective == pytest.approx(problem.objective(result.chosen), abs=1e-12)


@pytest.mark.parametrize("name", sorted(INSTANCES))
@pytest.mark.parametrize("solver", SOLVERS)
def test_exact_solvers_reach_the_brute_force_optimum(solver, name):
    if not capabilities(solver).exact:
        pytest.skip(f"{solver} is not exact")
    result, best = solved(solver, name), optimum(name)
    if best.value is None:
        assert result.status == "infeasible"
        return
    assert result.status == "optimal"
    assert result.objective == pytest.approx(best.value, abs=tolerance(best.value))


@pytest.mark.parametrize("name", sorted(INSTANCES))
@pytest.mark.parametrize("solver", SOLVERS)
def test_bounds_are_valid(solver, name):
    problem, result, best = instance(name), solved(solver, name), optimum(name)
    if best.value is None:
        return
    if result.has_placement:  # no placement can beat the optimum
        if problem.sense == "fix":
            assert result.objective <= best.value + 1e-9
        else:
            assert result.objective >= best.value - 1e-9
    if not capabilities(solver).has_bound:
        assert result.bound is None
        return
    if result.bound is None:
        return
    if problem.sense == "fix":
        assert result.bound >= best.value - 1e-7 * max(1.0, abs(best.value))
    else:
        assert result.bound <= best.value + 1e-7 * max(1.0, abs(best.value))
    if result.has_placement:
        assert result.gap == pytest.approx(
            abs(result.bound - result.objective) / max(abs(result.objective), 1e-9), abs=1e-9)


@pytest.mark.parametrize("name", ["fix-k2-groups", "min-coverage-weights"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_same_seed_gives_the_same_answer(solver, name):
    if not capabilities(solver).deterministic:
        pytest.skip(f"{solver} does not promise determinism")
    problem = instance(name)
    if not solvers.get_solver(solver).supports(problem)[0]:
        pytest.skip("unsupported")
    first = solvers.solve(problem, solver=solver, seed=7)
    second = solvers.solve(problem, solver=solver, seed=7)
    np.testing.assert_array_equal(first.chosen, second.chosen)
    assert first.objective == second.objective
    assert first.status == second.status


@pytest.mark.parametrize("solver", SOLVERS)
def test_time_limit_is_honoured(solver):
    if not capabilities(solver).time_limit:
        pytest.skip(f"{solver} has no time limit")
    problem = hard_instance()
    supported, reason = solvers.get_solver(solver).supports(problem)
    if not supported:
        pytest.skip(reason)
    result = solvers.solve(problem, solver=solver, time_limit=TIME_LIMIT, seed=0)
    assert result.seconds <= TIME_LIMIT + TIME_SLACK
    allowed = ("time_limit", "optimal") if capabilities(solver).exact else \
        ("time_limit", "optimal", "feasible")
    assert result.status in allowed
    assert result.has_placement
    assert problem.is_feasible(result.chosen)
    assert result.objective == pytest.approx(problem.objective(result.chosen))
    if result.bound is not None:
        assert result.bound >= result.objective - 1e-9
