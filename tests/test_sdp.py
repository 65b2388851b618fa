"""The ``sdp`` solver (Lovász–Schrijver N+ relaxation), its size control, and the bounds API.

Checked against brute force on the shared small instances (FIX and MIN): LP ≥ SDP ≥ optimum
for FIX (reversed for MIN), the SDP strictly tighter than the LP where the LP is weak
(k = 2, Table 4.2 style), the rounded placement feasible, the bound valid even from poor
multipliers, and a model too large for the memory limit refused with a useful message.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from solver_instances import INSTANCES, brute_force, instance, random_coverage
from solver_instances import solved as shared_solve

import camplan
from camplan.problems import Problem
from camplan.solvers import UnsupportedProblemError, solve
from camplan.solvers import sdp as sdp_module
from camplan.solvers.bounds import attach_bound, bound
from camplan.solvers.sdp import (
    SdpTooLargeError,
    lifted_model,
    lifted_size,
    safe_bound,
    solve_lifted,
)

# found without importing: cvxpy's import (about 1.3 CPU s) would be paid at collection by
# every xdist worker, not only by the one that runs this file
if importlib.util.find_spec("cvxpy") is None or importlib.util.find_spec("scs") is None:
    pytest.skip("the sdp solver needs cvxpy and scs", allow_module_level=True)

FEASIBLE = sorted(name for name in INSTANCES if name != "min-infeasible")
#: The LP and SDP bounds are compared within this (relative) solver tolerance; the SDP's safe
#: bound pays for SCS's inaccuracy by a small correction, so it may exceed a tight LP bound.
SOLVER_TOLERANCE = 2e-3
#: Instances whose LP relaxation is weak (k = 2 or fractional coverage, a coverage fraction):
#: the SDP bound must be strictly tighter.
WEAK_LP = ["fix-k2-groups", "fix-penalty-k2-forced", "fix-fractional", "fix-budget-exactly-one",
           "min-coverage-weights"]


@functools.cache
def optimum(name: str) -> float | None:
    return brute_force(instance(name)).value


def solved(name: str):
    """The session's seed-0 sdp run on ``name`` (shared with the conformance suite)."""
    return shared_solve("sdp", name)


@functools.cache
def bounds_of(name: str) -> tuple[float, float]:
    """(LP bound, SDP safe bound), neither rounded to the objective's lattice."""
    return bound(instance(name), "lp", tighten=False), solved(name).info["safe_bound"]


def _scaled(value: float) -> float:
    return max(1.0, abs(value))


@functools.cache
def table_4_2_small() -> Problem:
    """The 56-variable, 2-camera instance of benchmarks/table_4_2.py: every 4th wall position
    of environments/square.yaml (29 candidates that see something) and 27 of the distinct
    target rows seen twice, evenly spaced."""
    study = camplan.load_study(Path(__file__).resolve().parents[1] / "environments" /
                               "square.yaml")
    visibility = study.visibility()
    full = study.problem(visibility, cameras=2)
    labels = np.asarray(visibility.candidates.location)
    matrix = full.matrix
    columns = np.flatnonzero(np.isin(labels, np.unique(labels)[::4])
                             & (np.diff(matrix.tocsc().indptr) > 0))
    problem = Problem.from_coverage(matrix[:, columns], "fix", k=2, cameras=2,
                                    groups=labels[columns])
    views = np.asarray(problem.matrix.sum(axis=1)).ravel()
    problem = problem.select_targets(np.flatnonzero(views >= 2)).collapsed()[0]
    rows = 56 - problem.n_candidates
    keep = np.unique(np.linspace(0, problem.n_targets - 1, rows).round().astype(np.int64))
    return problem.select_targets(keep).replace(weights=None)


# ------------------------------------------------------------------ bounds against brute force


@pytest.mark.parametrize("name", FEASIBLE)
def test_lp_bound_is_no_tighter_than_the_sdp_bound_which_is_valid(name):
    problem = instance(name)
    lp_value, sdp_value = bounds_of(name)
    best = optimum(name)
    tolerance = SOLVER_TOLERANCE * _scaled(lp_value)
    if problem.sense == "fix":
        assert lp_value >= sdp_value - tolerance
        assert sdp_value >= best - 1e-7 * _scaled(best)  # the safe bound is never invalid
    else:
        assert lp_value <= sdp_value + tolerance
        assert sdp_value <= best + 1e-7 * _scaled(best)


@pytest.mark.parametrize("name", WEAK_LP)
def test_sdp_is_strictly_tighter_than_lp_where_the_lp_is_weak(name):
    problem = instance(name)
    lp_value, sdp_value = bounds_of(name)
    best = optimum(name)
    gap = abs(lp_value - best)
    assert gap > 0.01
    if problem.sense == "fix":
        assert sdp_value < lp_value - 0.3 * gap
    else:
        assert sdp_value > lp_value + 0.3 * gap


def test_table_4_2_style_instance_sdp_closes_the_lp_gap():
    """On a trimmed instance of the size of one row of Table 4.2 (56 variables, the trim of
    benchmarks/table_4_2.py), the SDP bound is far tighter than the LP's and its rounding
    finds the optimum. The LP value 11.5 is this trim's, pinned as a regression value; the
    trim is camplan's choice, not the dissertation's instance."""
    problem = table_4_2_small()
    assert problem.n_candidates + problem.n_targets == 56
    lp_value = bound(problem, "lp", tighten=False)
    result = solve(problem, "sdp")
    optimal = solve(problem, "bip", gap=0)
    assert optimal.status == "optimal"
    sdp_value = result.info["safe_bound"]
    assert lp_value == pytest.approx(11.5, abs=1e-6)  # this trim's LP value (regression)
    assert optimal.objective <= sdp_value + 1e-7 < lp_value - 1
    assert result.bound == math.floor(sdp_value + 1e-6)  # integer objective: lattice bound
    assert problem.is_feasible(result.chosen)
    assert result.objective == optimal.objective  # the rounding of Y finds the optimum
    assert result.status == "optimal" and result.gap == 0


@pytest.mark.parametrize("name", ["fix-penalty-k2-forced", "min-k2-groups"])
def test_bound_function_matches_the_solver(name):
    problem = instance(name)
    raw = bound(problem, "sdp", tighten=False)
    assert raw == pytest.approx(bounds_of(name)[1], abs=1e-9)
    assert bound(problem, "sdp") == solved(name).bound  # rounded to the integer lattice
    assert bound(problem, "lp") == solve(problem, "lp").bound


def test_bound_is_infinite_for_an_infeasible_problem():
    problem = instance("min-infeasible")
    assert bound(problem, "lp") == math.inf
    assert bound(problem, "sdp") == math.inf
    fix = Problem.from_coverage(np.ones((3, 3)), "fix", k=1, exactly_one=[[0, 1]],
                                forced_out=[0])
    assert np.isfinite(bound(fix, "sdp"))


def test_bound_rejects_unknown_methods_and_options():
    problem = instance("fix-k1")
    with pytest.raises(ValueError, match="method"):
        bound(problem, "qp")
    with pytest.raises(TypeError, match="unknown options"):
        bound(problem, "lp", lift="cameras")
    with pytest.raises(ValueError, match="lift"):
        bound(problem, "sdp", lift="targets")


# ------------------------------------------------------------------ the solver


@pytest.mark.parametrize("name", FEASIBLE)
def test_rounded_placement_is_feasible_and_within_the_bound(name):
    problem = instance(name)
    result = solved(name)
    assert result.has_placement and problem.is_feasible(result.chosen)
    assert result.objective == pytest.approx(problem.objective(result.chosen), abs=1e-12)
    best = optimum(name)
    if problem.sense == "fix":
        assert result.objective <= best + 1e-9 <= result.bound + 2e-9 + 1e-7 * _scaled(best)
    else:
        assert result.objective >= best - 1e-9 >= result.bound - 2e-9 - 1e-7 * _scaled(best)
    for key in ("lifted_order", "lifted_rows", "lifted_nonzeros", "lifted_estimated_bytes",
                "safe_bound", "sdp_value", "psd_correction", "rounding"):
        assert key in result.info
    assert result.info["psd_correction"] <= 0


def test_randomized_rounding_is_seeded():
    problem = instance("fix-penalty-k2-forced")
    first = solve(problem, "sdp", seed=5, rounds=8)
    second = solve(problem, "sdp", seed=5, rounds=8)
    np.testing.assert_array_equal(first.chosen, second.chosen)
    assert solve(problem, "sdp", rounds=0).info["rounding"] == "diagonal"


def test_infeasible_problem_is_reported_infeasible():
    result = solve(instance("min-infeasible"), "sdp")
    assert result.status == "infeasible" and result.objective is None


def test_clarabel_agrees_with_scs_and_is_more_accurate():
    problem = instance("fix-k2-groups")
    scs = solve(problem, "sdp", lift="cameras")
    clarabel = solve(problem, "sdp", lift="cameras", backend="clarabel")
    assert clarabel.info["native_status"] in ("optimal", "optimal_inaccurate")
    assert clarabel.info["safe_bound"] == pytest.approx(clarabel.info["sdp_value"], abs=1e-4)
    assert clarabel.info["safe_bound"] == pytest.approx(scs.info["safe_bound"], abs=0.2)
    assert clarabel.info["safe_bound"] >= optimum("fix-k2-groups") - 1e-7
    assert abs(clarabel.info["psd_correction"]) <= abs(scs.info["psd_correction"]) + 1e-6


def test_solver_options_are_validated():
    with pytest.raises(ValueError, match="backend"):
        solve(instance("fix-k1"), "sdp", backend="mosek")
    with pytest.raises(ValueError, match="products"):
        solve(instance("fix-k1"), "sdp", products="some")
    with pytest.raises(ValueError, match="rounds"):
        solve(instance("fix-k1"), "sdp", rounds=-1)


def test_connectivity_is_declared_unsupported():
    problem = Problem.from_coverage(np.eye(4), "fix", cameras=2,
                                    connectivity=sp.csr_matrix(np.diag(np.ones(3), 1)))
    supported, why = sdp_module.Sdp.supports(problem)
    assert not supported and "connectivity" in why
    with pytest.raises(UnsupportedProblemError):
        solve(problem, "sdp")


# ------------------------------------------------------------------ the safe bound


def test_safe_bound_is_valid_for_inaccurate_and_arbitrary_multipliers():
    problem = instance("fix-penalty-k2-forced")
    best = optimum("fix-penalty-k2-forced")
    model = lifted_model(problem)
    rough = solve_lifted(model, "scs", max_iters=30)  # far from converged
    assert rough.bound >= best - 1e-7
    assert rough.psd_correction < 0
    # Even all-zero multipliers give a valid (weak) bound: −T · λ_min(−C).
    zero_lower, _ = safe_bound(model, np.zeros(model.G.shape[0]), np.zeros(model.E.shape[0]))
    assert model.sign * zero_lower >= best
    converged = solve_lifted(model, "scs", eps=1e-6)
    assert best - 1e-7 <= converged.bound <= rough.bound


def test_safe_bound_holds_for_min_with_poor_multipliers():
    problem = instance("min-coverage-weights")
    rough = solve_lifted(lifted_model(problem), "scs", max_iters=40)
    assert rough.bound <= optimum("min-coverage-weights") + 1e-7


# ------------------------------------------------------------------ size control


@functools.cache
def small_k2() -> Problem:
    """8 candidates in 4 location pairs, 16 targets, k = 2: small enough for Clarabel."""
    rng = np.random.default_rng(12)
    return Problem.from_coverage(random_coverage(rng, 16, 8, 0.45), "fix", k=2, cameras=3,
                                 groups=np.repeat(np.arange(4), 2))


def test_size_options_order_the_bounds():
    problem = small_k2()
    sizes, values = {}, {}
    for lift_mode in ("all", "cameras"):
        for products in ("own", "related", "all"):
            model = lifted_model(problem, lift=lift_mode, products=products)
            sizes[lift_mode, products] = model.size
            values[lift_mode, products] = solve_lifted(model, "clarabel").bound
    lp_value = bound(problem, "lp", tighten=False)
    assert values["all", "related"] < lp_value - 0.5  # the instance has an LP gap
    tolerance = 1e-5
    # Fewer products or a smaller PSD block: a smaller model and a weaker (larger) bound.
    for lift_mode in ("all", "cameras"):
        assert (sizes[lift_mode, "own"].nonzeros < sizes[lift_mode, "related"].nonzeros
                < sizes[lift_mode, "all"].nonzeros)
        assert (values[lift_mode, "all"] <= values[lift_mode, "related"] + tolerance
                <= values[lift_mode, "own"] + 2 * tolerance <= lp_value + 3 * tolerance)
    for products in ("own", "related", "all"):
        assert sizes["cameras", products].order == 1 + problem.n_candidates
        assert sizes["all", products].order > sizes["cameras", products].order
        assert values["all", products] <= values["cameras", products] + tolerance
    assert values["all", "all"] >= brute_force(problem).value - 1e-7


def test_auto_lift_uses_the_full_lift_for_small_models_and_cameras_beyond():
    small = lifted_size(instance("fix-k2-groups"))
    assert small.options.startswith("lift='all' (auto)")
    assert small.order == 1 + lifted_size(instance("fix-k2-groups"), lift="all").lifted_columns
    rng = np.random.default_rng(4)
    large = Problem.from_coverage(random_coverage(rng, 300, 30, 0.2), "fix", k=2, cameras=4)
    size = lifted_size(large)
    assert size.options.startswith("lift='cameras' (auto)")
    assert size.order == 1 + 30
    assert sdp_module.AUTO_FULL_ORDER < lifted_size(large, lift="all").order


def test_lifted_size_is_reported_before_solving_and_estimates_the_model():
    problem = instance("fix-k2-groups")
    estimate = lifted_size(problem)
    model = lifted_model(problem)
    assert estimate.order == model.size.order == model.order
    assert model.size.rows <= estimate.rows
    assert model.size.nonzeros <= estimate.nonzeros
    assert model.G.nnz + model.E.nnz == model.size.nonzeros
    assert "PSD order" in str(estimate)


def test_too_large_a_model_is_refused_with_a_useful_message():
    problem = instance("fix-k2-groups")
    size = lifted_size(problem)
    with pytest.raises(SdpTooLargeError) as caught:
        solve(problem, "sdp", memory_limit=size.estimated_bytes / 2)
    message = str(caught.value)
    assert "memory_limit" in message and "lift='cameras'" in message
    assert "products='own'" in message
    assert caught.value.size.estimated_bytes == size.estimated_bytes
    with pytest.raises(SdpTooLargeError, match="products='related'"):
        solve(problem, "sdp", products="all", memory_limit=1e5)
    with pytest.raises(SdpTooLargeError, match="backend='scs'"):
        solve(problem, "sdp", backend="clarabel", memory_limit=1e5)


def test_a_model_that_would_exhaust_memory_is_refused_quickly_by_default():
    # 2000 candidates × 6000 targets, k = 2: the full N+ operator would need terabytes.
    rng = np.random.default_rng(0)
    problem = Problem.from_coverage(random_coverage(rng, 6000, 2000, 0.01), "fix", k=2,
                                    cameras=20)
    # Refused before anything proportional to the model is allocated: count memory, not
    # seconds (a loaded machine can make any step slow).
    tracemalloc.start()
    try:
        with pytest.raises(SdpTooLargeError, match="refusing to build it") as caught:
            solve(problem, "sdp", products="all")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2 * 10**9
    assert caught.value.size.estimated_bytes > 100 * sdp_module.DEFAULT_MEMORY_LIMIT
    assert "lift='cameras'" in str(caught.value)


def test_a_time_limit_too_short_for_the_model_returns_the_greedy_placement(hard_problem):
    problem = hard_problem
    result = solve(problem, "sdp", time_limit=0.05)
    assert result.status == "time_limit" and result.bound is None
    assert "time limit" in result.message
    assert problem.is_feasible(result.chosen)


# ------------------------------------------------------------------ attach_bound


def test_attach_bound_gives_a_heuristic_the_sdp_bound_and_gap():
    problem = instance("fix-k2-groups")
    result = solve(problem, "greedy")
    own = result.bound
    attach_bound(result, problem, "sdp")
    assert result.info["bound_method"] == "sdp"
    assert result.bound <= (own if own is not None else math.inf)
    assert result.bound >= optimum("fix-k2-groups") - 1e-7
    assert result.gap == pytest.approx(abs(result.bound - result.objective) / result.objective)
    assert result.trace[-1][2] == result.bound
    # The LP bound is weaker here: attaching it keeps the SDP bound.
    kept = result.bound
    attach_bound(result, problem, "lp")
    assert result.bound == kept and result.info["lp_bound"] > kept


def test_attach_bound_proves_optimality_when_the_bound_meets_the_objective():
    problem = instance("min-k2-groups")
    result = attach_bound(solve(problem, "swap", seed=0), problem, "sdp")
    if result.objective == optimum("min-k2-groups"):
        assert result.gap == 0 and result.status == "optimal"


def test_attach_bound_keeps_the_result_when_the_sdp_is_refused():
    problem = instance("fix-k1")
    result = solve(problem, "greedy")
    before = (result.bound, result.gap)
    attach_bound(result, problem, "sdp", memory_limit=1e3)
    assert (result.bound, result.gap) == before
    assert "memory_limit" in result.info["bound_message"]
    assert "memory_limit" in result.message
