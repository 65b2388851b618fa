"""The exact solvers (bip with HiGHS, bip-cbc with CBC), the LP relaxation, and the registry."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse as sp
from solver_instances import brute_force, instance

from camplan import solvers
from camplan.problems import Problem, Tracking, UnreachableSamplesError, formulate
from camplan.solvers import (
    Capabilities,
    Solver,
    SolverUnavailableError,
    UnsupportedProblemError,
    register,
)
from camplan.solvers.registry import _REGISTRY

EXACT = ["bip", "bip-cbc"]


def test_lp_bound_is_the_relaxation_optimum():
    from scipy.optimize import Bounds, LinearConstraint, milp

    problem = instance("fix-k2-groups")
    relaxed = formulate(problem.collapsed()[0]).relaxed()
    sign = -1.0 if relaxed.maximize else 1.0
    reference = milp(sign * relaxed.objective, bounds=Bounds(relaxed.lower, relaxed.upper),
                     constraints=LinearConstraint(relaxed.constraints, relaxed.row_lower,
                                                  relaxed.row_upper))
    result = solvers.solve(problem, solver="lp")
    assert result.bound == pytest.approx(sign * reference.fun + relaxed.offset, rel=1e-7)
    assert result.info["fractional_candidates"] > 0


def test_lp_reports_optimal_when_the_rounding_meets_the_bound():
    matrix = np.eye(4)  # disjoint cameras: the relaxation is integral
    result = solvers.solve(Problem.from_coverage(matrix, "fix", cameras=2,
                                                 weights=[4, 3, 2, 1]), solver="lp")
    assert result.status == "optimal"
    np.testing.assert_array_equal(result.chosen, [0, 1])
    assert result.gap == 0.0


@pytest.mark.parametrize("solver", [*EXACT, "lp"])
def test_infeasible_problems_are_reported(solver):
    # Every sample of the path must be seen, but one camera cannot see them all.
    problem = Problem.from_coverage(np.eye(3), "fix", cameras=1,
                                    tracking=Tracking([[0, 1, 2]], 0.0, n_samples=3))
    result = solvers.solve(problem, solver=solver)
    assert result.status == "infeasible"
    assert result.objective is None and result.bound is None and result.chosen.size == 0


@pytest.mark.parametrize("solver", [*EXACT, "lp"])
def test_unreachable_samples_stop_min_before_solving(solver):
    problem = Problem.from_coverage(np.array([[1.0, 0], [0, 0]]), "min")
    with pytest.raises(UnreachableSamplesError, match="drop_unreachable"):
        solvers.solve(problem, solver=solver)
    assert solvers.solve(problem.drop_unreachable(), solver=solver).objective == 1.0


def test_bip_cbc_returns_its_warm_start_when_cbc_gives_no_result():
    # No time is left to start CBC: the feasible warm start is the answer, nothing proven.
    problem = instance("fix-k2-groups")
    best = brute_force(problem)
    result = solvers.solve(problem, "bip-cbc", warm_start=best.placement, time_limit=1e-6)
    assert result.status == "time_limit" and result.bound is None
    np.testing.assert_array_equal(result.chosen, best.placement)
    assert "no time left to start CBC" in result.message
    assert "warm start is returned" in result.message


@pytest.mark.parametrize("solver", EXACT)
def test_warm_start_is_used(solver, hard_problem):
    problem = instance("fix-k2-groups")
    best = brute_force(problem)
    result = solvers.solve(problem, solver=solver, warm_start=best.placement)
    assert result.objective == pytest.approx(best.value)
    hard = hard_problem
    greedy = solvers.solve(hard, solver=solver, warm_start="greedy", time_limit=0.4)
    # "greedy" is the greedy solver, the same algorithm as swap's start="greedy".
    assert greedy.objective >= solvers.solve(hard, "greedy").objective - 1e-9
    with pytest.raises(ValueError, match="warm_start"):
        solvers.solve(problem, solver=solver, warm_start="best")


def test_bip_options():
    problem = instance("fix-k2-groups")
    best = brute_force(problem).value
    assert solvers.solve(problem, solver="bip", threads=1).objective == pytest.approx(best)
    assert solvers.solve(problem, solver="bip", threads=2,
                         presolve=False).objective == pytest.approx(best)
    loose = solvers.solve(problem, solver="bip", gap=0.5)
    assert loose.status == "optimal" and loose.gap <= 0.5 + 1e-9
    assert solvers.solve(problem, solver="bip",
                         highs_options={"mip_heuristic_effort": 0.5}).status == "optimal"
    with pytest.raises(ValueError, match="gap"):
        solvers.solve(problem, solver="bip", gap=-1)
    with pytest.raises(ValueError, match="threads"):
        solvers.solve(problem, solver="bip", threads=0)
    with pytest.raises(ValueError, match="HiGHS rejected"):
        solvers.solve(problem, solver="bip", highs_options={"no_such_option": 1})
    with pytest.raises(TypeError, match="unexpected keyword argument 'gap'"):
        solvers.solve(problem, solver="lp", gap=0.1)


@pytest.mark.parametrize("solver", [*EXACT, "lp"])
def test_identical_rows_are_collapsed_and_the_result_is_unchanged(solver):
    rng = np.random.default_rng(4)
    pattern = sp.csr_matrix((rng.random((30, 10)) < 0.3).astype(float))
    problem = Problem.from_coverage(sp.vstack([pattern] * 20).tocsr(), "fix", k=1, cameras=3)
    collapsed = solvers.solve(problem, solver=solver)
    assert collapsed.info["rows"] == 600 and collapsed.info["collapsed_rows"] <= 30
    full = solvers.solve(problem, solver=solver, collapse=False)
    assert full.info["collapsed_rows"] == 600
    assert collapsed.objective == pytest.approx(full.objective)
    assert collapsed.objective == pytest.approx(problem.objective(collapsed.chosen))


def test_bip_and_bip_cbc_agree_on_weighted_min():
    rng = np.random.default_rng(12)
    matrix = sp.csr_matrix((rng.random((200, 60)) < 0.08).astype(float))
    problem = Problem.from_coverage(matrix, "min", costs=rng.integers(1, 10, 60).astype(float))
    problem = problem.drop_unreachable()
    highs, cbc = solvers.solve(problem, "bip"), solvers.solve(problem, "bip-cbc")
    assert highs.status == cbc.status == "optimal"
    assert highs.objective == cbc.objective == highs.bound == cbc.bound


# ---------------------------------------------------------------- interface and registry


def test_available_lists_the_builtin_solvers():
    status = solvers.available()
    for name in ("bip", "bip-cbc", "lp"):
        assert status[name] == (True, "")


def test_unknown_solver_and_bad_arguments_give_clear_errors():
    problem = instance("fix-k1")
    with pytest.raises(ValueError, match=r"unknown solver 'nope'.*bip"):
        solvers.solve(problem, solver="nope")
    with pytest.raises(ValueError, match="time_limit"):
        solvers.solve(problem, time_limit=-1)
    with pytest.raises(ValueError, match="seed"):
        solvers.solve(problem, seed=-3)
    with pytest.raises(TypeError, match="Problem"):
        solvers.solve(np.eye(3))


def test_a_missing_optional_package_disables_only_its_solver():
    @register
    class NeedsMissing(Solver):
        name = "test-needs-missing"
        requires = (("camplan_no_such_backend", "no-such-backend"),)

    try:
        ok, why = solvers.available()["test-needs-missing"]
        assert not ok and "pip install no-such-backend" in why
        with pytest.raises(SolverUnavailableError, match="no-such-backend"):
            solvers.solve(instance("fix-k1"), solver="test-needs-missing")
        assert solvers.available()["bip"] == (True, "")
    finally:
        del _REGISTRY["test-needs-missing"]


def test_capabilities_are_checked_before_solving():
    @register
    class FixOnly(Solver):
        name = "test-fix-only"
        capabilities = Capabilities(senses=frozenset({"fix"}),
                                    features=frozenset({"cameras"}))

        def _solve(self, problem, time_limit, seed, clock):
            return self.finish(problem, clock, [], "feasible")

    try:
        plain = instance("fix-k1").replace(weights=None)
        assert solvers.solve(plain, solver="test-fix-only").objective == 0.0
        with pytest.raises(UnsupportedProblemError, match="MIN"):
            solvers.solve(instance("min-k1-costs"), solver="test-fix-only")
        with pytest.raises(UnsupportedProblemError, match="groups"):
            solvers.solve(instance("fix-k2-groups"), solver="test-fix-only")
    finally:
        del _REGISTRY["test-fix-only"]


def test_finish_never_reports_an_infeasible_placement_as_a_solution():
    class Liar(Solver):
        name = "test-liar"

        def _solve(self, problem, time_limit, seed, clock):
            return self.finish(problem, clock, np.arange(problem.n_candidates), "optimal",
                               bound=1e9)

    result = Liar().solve(instance("fix-k1"))  # all 12 cameras, but at most 3 allowed
    assert result.status == "error" and result.objective is None
    assert "at most 3" in result.message


def test_registering_is_checked():
    with pytest.raises(TypeError):
        register(object)

    class Nameless(Solver):
        pass

    with pytest.raises(ValueError, match="name"):
        register(Nameless)

    class Clash(Solver):
        name = "bip"

    with pytest.raises(ValueError, match="already registered"):
        register(Clash)


def test_result_serializes_to_json_and_keeps_the_solver_state():
    solver = solvers.get_solver("bip")()
    result = solver.solve(instance("fix-k1"), time_limit=10)
    assert solver.result_ is result
    payload = json.loads(json.dumps(result.to_dict()))
    assert payload["solver"] == "bip" and payload["status"] == "optimal"
    assert payload["chosen"] == result.chosen.tolist()
    assert "bip" in repr(result)


def test_highs_prints_nothing_on_stdout():
    code = (
        "import numpy as np\n"
        "from camplan.problems import Problem\n"
        "from camplan import solvers\n"
        "solvers.solve(Problem.from_coverage(np.eye(3), 'fix', cameras=1))\n"
        "solvers.solve(Problem.from_coverage(np.eye(3), 'fix', cameras=1), solver='lp')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=120)
    assert done.stdout == ""


def test_lp_rounding_bridges_connectivity_on_min():
    # A path 0 - 1 - ... - 5 where only the two ends see anything: the rounding must add the
    # blind cameras between them (it used to stop with status "error" and no placement).
    adjacency = sp.csr_matrix(np.diag(np.ones(5), 1))
    matrix = np.zeros((2, 6))
    matrix[0, 0] = matrix[1, 5] = 1
    problem = Problem.from_coverage(matrix, "min", connectivity=adjacency)
    result = solvers.solve(problem, "lp")
    assert result.status in ("feasible", "optimal"), result.message
    np.testing.assert_array_equal(result.chosen, np.arange(6))


@pytest.mark.parametrize("name", ["fix-k1", "min-k1-costs"])
def test_a_bound_the_placement_beats_is_dropped_and_optimal_is_not_claimed(name):
    # the rule every solver's result goes through (Solver.finish): a backend that says
    # "optimal" with a bound on the wrong side of its own feasible placement has no proof
    from camplan.solvers.termination import Clock

    problem = instance(name)
    exact = solvers.solve(problem, solver="bip")
    wrong_side = -1.0 if problem.sense == "fix" else 1.0
    solver = solvers.get_solver("bip")()
    result = solver.finish(problem, Clock(), exact.chosen, "optimal",
                           bound=exact.objective + wrong_side * 5.0)
    assert (result.status, result.bound, result.gap) == ("feasible", None, None)
    assert result.objective == exact.objective and "wrong side" in result.message
    within = solver.finish(problem, Clock(), exact.chosen, "optimal", bound=exact.objective)
    assert (within.status, within.bound) == ("optimal", exact.objective)


def test_an_error_stop_with_a_solution_keeps_its_bound_unless_the_placement_beats_it():
    # a backend stopping with an error status but a feasible solution (HiGHS near a memory
    # cap, SCIP with numerical troubles) is "feasible" first, so its dual bound is kept;
    # Solver.finish still drops one the placement beats
    from camplan.solvers.base import stop_outcome
    from camplan.solvers.termination import Clock

    assert stop_outcome("error", True, 12.0) == ("feasible", 12.0)
    assert stop_outcome("error", False, 12.0) == ("error", None)
    assert stop_outcome("time_limit", True, 12.0) == ("time_limit", 12.0)
    problem = instance("fix-k1")
    exact = solvers.solve(problem, solver="bip")
    solver = solvers.get_solver("bip")()
    for given, kept in ((exact.objective + 3.0, exact.objective + 3.0),
                        (exact.objective - 5.0, None)):
        status, bound = stop_outcome("error", True, given)
        result = solver.finish(problem, Clock(), exact.chosen, status, bound=bound)
        assert (result.status, result.objective, result.bound) == ("feasible", exact.objective,
                                                                   kept)
