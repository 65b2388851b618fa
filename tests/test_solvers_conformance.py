"""Conformance: every registered solver, every shared instance, every promise it declares.

Parametrized over `camplan.solvers.registered()`, so a solver added later is tested as soon as
it registers. Checks are chosen by the solver's `Capabilities` (scikit-learn
``estimator_checks`` style): a problem the solver does not support is skipped with the
solver's own reason; a promise a solver cannot keep for a known reason is an explicit
``xfail`` listed in `KNOWN_LIMITS`. The instances are the basic ones of `solver_instances`
plus one per optional family (stereo, tracking, connectivity, localization, partial
coverage), each checked against the brute-force optimum; the solvers that read a matrix out
of core also solve every basic instance as blocks, to the in-memory answer.
"""

from __future__ import annotations

import functools
import threading

import numpy as np
import pytest
from solver_instances import INSTANCES, brute_force, family_instances, instance, problem_named
from solver_instances import solved as shared_solve

from camplan import interrupt, solvers
from camplan.problems.columns import CsrColumns
from camplan.solvers import STATUSES, SolveResult
from camplan.solvers.auto import OUT_OF_CORE as OUT_OF_CORE_MEMBER

SOLVERS = solvers.registered()
#: The solvers that read an out-of-core matrix (the feature ``out_of_core``).
OUT_OF_CORE = [name for name in SOLVERS
               if "out_of_core" in solvers.get_solver(name).capabilities.features]
NAMES = sorted(INSTANCES) + sorted(family_instances())

#: The time-limit test's limit, and the wall-clock slack allowed beyond it. The slack is
#: deliberately generous (this runs on a loaded 2-core machine): it covers a backend's process
#: start (CBC is a subprocess), reading its answer and evaluating the placement; the check
#: is that the solver stops near the limit instead of running to the end (`hard_instance`
#: takes HiGHS tens of seconds to close).
TIME_LIMIT = 0.5
TIME_SLACK = 5.0

#: (solver, check) → why the promise does not hold.
KNOWN_LIMITS = {
    ("bip-cbc", "interrupt"): "CBC is a PuLP subprocess: a terminal Ctrl-C reaches it, the "
                              "camplan.interrupt flag does not",
    ("sdp", "interrupt"): "SCS/Clarabel run inside one cvxpy call without a callback",
}

#: Options that make a run last far longer than the interrupt test's timer.
LONG_RUN = {
    "annealing": {"restarts": 10_000},
    "metropolis": {"moves": 10**10},
    "marginal": {"draws": 10**9},
    "swap": {"restarts": 10**6, "start": "random"},
}


@functools.cache
def optimum(name: str):
    return brute_force(problem_named(name))


def solved(solver: str, name: str) -> SolveResult:
    """The session's seed-0 run of ``solver`` on instance ``name`` (skipped when unsupported)."""
    supported, reason = solvers.get_solver(solver).supports(problem_named(name))
    if not supported:
        pytest.skip(reason)
    return shared_solve(solver, name)


def capabilities(solver: str):
    return solvers.get_solver(solver).capabilities


def known_limit(solver: str, check: str) -> None:
    """xfail (without running: each would run for minutes) when `KNOWN_LIMITS` lists it."""
    reason = KNOWN_LIMITS.get((solver, check))
    if reason:
        pytest.xfail(reason)


def tolerance(value: float) -> float:
    # bip/bip-cbc stop at a relative gap of 1e-4 by default.
    return 1e-4 * max(1.0, abs(value)) + 1e-9


def test_the_builtin_solvers_are_registered():
    assert {"annealing", "bip", "bip-cbc", "greedy", "lp", "marginal", "metropolis", "sdp",
            "swap"} <= set(SOLVERS)


def test_capabilities_carry_information():
    # Flags that are the same for every solver say nothing; each one must split them.
    for flag in ("exact", "has_bound", "randomized"):
        values = {getattr(capabilities(name), flag) for name in SOLVERS}
        assert values == {True, False}, flag


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("solver", SOLVERS)
def test_result_is_well_formed(solver, name):
    result = solved(solver, name)
    assert result.solver == solver
    assert result.status in STATUSES
    assert result.chosen.dtype == np.int64
    assert np.all(np.diff(result.chosen) > 0), "chosen must be sorted and unique"
    assert result.selected is result.chosen
    assert result.seconds >= 0
    assert result.trace_array().shape == (len(result.trace), 3)
    times = [row[0] for row in result.trace]
    assert times == sorted(times)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("solver", SOLVERS)
def test_placement_is_feasible_and_objective_is_exact(solver, name):
    problem, result = problem_named(name), solved(solver, name)
    if optimum(name).value is None:
        assert result.objective is None
        # A solver with a proven bound proves it ("infeasible"); a heuristic reports "error"
        # with the constraint its best placement violates — never "feasible" or "optimal".
        declared = capabilities(solver)
        expected = "infeasible" if declared.has_bound and declared.bound_always else "error"
        assert result.status == expected, (result.status, result.message)
        assert result.message
        return
    assert result.has_placement, f"{result.status}: {result.message}"
    assert result.status in ("optimal", "feasible")
    assert problem.is_feasible(result.chosen), problem.is_feasible(result.chosen)
    assert result.objective == pytest.approx(problem.objective(result.chosen), abs=1e-12)


@pytest.mark.parametrize("name", sorted(INSTANCES))
@pytest.mark.parametrize("solver", OUT_OF_CORE)
def test_out_of_core_gives_the_in_memory_answer(solver, name):
    """The out-of-core leg: the instance's matrix as a `ColumnSource` of 5 candidates × 2
    target ranges a block, read through the streamed code paths, gives the in-memory answer
    (auto's: that of the member it runs out of core)."""
    problem = problem_named(name)
    streamed = problem.replace(matrix=CsrColumns(problem.matrix, width=5, row_blocks=2))
    supported, reason = solvers.get_solver(solver).supports(streamed)
    if not supported:
        pytest.skip(reason)
    expected = solved(OUT_OF_CORE_MEMBER if solver == "auto" else solver, name)
    result = solvers.solve(streamed, solver, seed=0)
    assert (result.status, result.objective) == (expected.status, expected.objective)
    if expected.has_placement:
        np.testing.assert_array_equal(result.chosen, expected.chosen)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("solver", SOLVERS)
def test_exact_solvers_reach_the_brute_force_optimum(solver, name):
    if not capabilities(solver).exact:
        pytest.skip(f"{solver} is not exact")
    result, best = solved(solver, name), optimum(name)
    if best.value is None:
        assert result.status == "infeasible"
        return
    assert result.status == "optimal", result.message
    assert result.objective == pytest.approx(best.value, abs=tolerance(best.value))
    assert result.bound == pytest.approx(best.value, abs=tolerance(best.value) + 1e-6)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("solver", SOLVERS)
def test_bounds_are_valid_and_promised_bounds_are_there(solver, name):
    problem, result, best = problem_named(name), solved(solver, name), optimum(name)
    if best.value is None:
        return
    if problem.sense == "fix":
        assert result.objective <= best.value + 1e-9
    else:
        assert result.objective >= best.value - 1e-9
    declared = capabilities(solver)
    if not declared.has_bound:
        assert result.bound is None
        return
    if declared.bound_always:
        assert result.bound is not None, f"{solver} declares a bound: {result.message}"
    if result.bound is None:
        return
    if problem.sense == "fix":
        assert result.bound >= best.value - 1e-7 * max(1.0, abs(best.value))
    else:
        assert result.bound <= best.value + 1e-7 * max(1.0, abs(best.value))
    assert result.gap == pytest.approx(
        abs(result.bound - result.objective) / max(abs(result.objective), 1e-9), abs=1e-9)


@pytest.mark.parametrize("name", ["fix-k2-groups", "min-coverage-weights"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_seeds_fix_the_answer(solver, name):
    problem = instance(name)
    if not solvers.get_solver(solver).supports(problem)[0]:
        pytest.skip("unsupported")
    # a second seed-0 run against the session's first one (`solved`, maybe run long before)
    first = solved(solver, name)
    again = solvers.solve(problem, solver=solver, seed=0)
    np.testing.assert_array_equal(first.chosen, again.chosen)
    assert (first.objective, first.status) == (again.objective, again.status)
    if not capabilities(solver).randomized:
        # Not randomized: the seed does not matter at all (compare runs it once).
        other = solvers.solve(problem, solver=solver, seed=8)
        np.testing.assert_array_equal(first.chosen, other.chosen)


@pytest.mark.parametrize("solver", SOLVERS)
def test_time_limit_returns_the_incumbent_with_status_bound_and_gap(solver, hard_problem):
    problem = hard_problem
    supported, reason = solvers.get_solver(solver).supports(problem)
    if not supported:
        pytest.skip(reason)
    result = solvers.solve(problem, solver=solver, time_limit=TIME_LIMIT, seed=0)
    assert result.seconds <= TIME_LIMIT + TIME_SLACK
    allowed = ("time_limit", "optimal") if capabilities(solver).exact else \
        ("time_limit", "optimal", "feasible")
    assert result.status in allowed
    assert result.has_placement and problem.is_feasible(result.chosen)
    assert result.objective == pytest.approx(problem.objective(result.chosen))
    if capabilities(solver).exact:
        assert result.bound is not None and result.bound >= result.objective - 1e-9
        assert result.gap == pytest.approx(
            (result.bound - result.objective) / result.objective)
    for _, objective, bound in result.trace:
        if objective is not None and bound is not None:
            assert bound >= objective - 1e-6


@pytest.fixture
def stop_flag():
    interrupt.clear()
    yield
    interrupt.clear()


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_stop_requested_before_the_solve_returns_interrupted(solver, stop_flag):
    problem = instance("fix-k2-groups")
    supported, reason = solvers.get_solver(solver).supports(problem)
    if not supported:
        pytest.skip(reason)
    interrupt.request()
    result = solvers.solve(problem, solver=solver, seed=0)
    if result.status == "optimal":
        assert capabilities(solver).exact  # proved before its first check: nothing to stop
        return
    assert result.status == "interrupted", (result.status, result.message)
    if result.has_placement:
        assert problem.is_feasible(result.chosen)


@pytest.mark.parametrize("solver", SOLVERS)
def test_ctrl_c_during_a_long_solve_stops_it_with_the_incumbent(solver, stop_flag, hard_problem):
    known_limit(solver, "interrupt")
    if solver not in LONG_RUN and not capabilities(solver).exact and solver != "sdp":
        pytest.skip(f"{solver} finishes hard_instance faster than the timer")
    problem = hard_problem
    supported, reason = solvers.get_solver(solver).supports(problem)
    if not supported:
        pytest.skip(reason)
    seen = []
    timer = threading.Timer(0.5, interrupt.request)
    timer.start()
    try:
        result = solvers.solve(problem, solver=solver, seed=0,
                               progress=lambda *row: seen.append(row),
                               **LONG_RUN.get(solver, {}))
    finally:
        timer.cancel()
    assert result.status == "interrupted", (result.status, result.message)
    # Generous slack for a loaded machine; uninterrupted, each of these runs for minutes.
    assert result.seconds < 20.0
    assert result.has_placement and problem.is_feasible(result.chosen)
    if capabilities(solver).exact:
        assert result.bound is not None and result.gap is not None
    assert seen and seen[-1][1] == pytest.approx(result.objective)


@pytest.mark.parametrize("solver", SOLVERS)
def test_progress_reports_the_answer(solver):
    problem = instance("fix-k1")
    rows = []
    result = solvers.solve(problem, solver=solver, progress=lambda *row: rows.append(row))
    assert rows, "progress is called at least with the final answer"
    assert all(len(row) == 3 for row in rows)
    assert rows[-1][1] == pytest.approx(result.objective)
