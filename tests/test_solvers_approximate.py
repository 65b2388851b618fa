"""The approximate solvers of issue 4: greedy (lazy and plain), swap, marginal, metropolis and
annealing, and the incremental kernels they share (`camplan.solvers._coverage`).

Correctness only — lazy == plain, feasibility, bookkeeping, determinism, limits, local and
global optimality on brute-forceable instances; timings live in ``benchmarks/``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from solver_instances import INSTANCES, brute_force, instance, random_coverage

from camplan import solvers
from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers import marginal as marginal_module
from camplan.solvers import swap as swap_module
from camplan.solvers.annealing import temperature_schedule
from camplan.solvers.base import Clock
from camplan.solvers.greedy import greedy_placement
from camplan.solvers.marginal import marginal_probabilities
from camplan.solvers.metropolis import Chain
from camplan.solvers.swap import local_search
from camplan.solvers.warm_start import initial_placement as start_placement

APPROXIMATE = ["greedy", "swap", "marginal", "metropolis", "annealing"]
#: Enough Metropolis proposals for the 12-candidate instances, small enough to stay fast.
MOVES = 60_000


@pytest.fixture(scope="module", autouse=True)
def _compiled():
    cov.warm_up()


def optimum(name: str) -> float | None:
    return brute_force(instance(name)).value


def random_problem(seed: int) -> Problem:
    """A random problem mixing the supported features (k, weights, costs, groups, budget,
    exactly-one, fractional entries, penalty, forced), FIX or MIN."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(8, 14)), int(rng.integers(20, 60))
    values = (rng.random((m, n)) < rng.uniform(0.15, 0.45)).astype(float)
    if rng.random() < 0.3:
        values *= np.where(rng.random((m, n)) < 0.5, 1.0, rng.random((m, n)))
    options: dict = {"k": int(rng.integers(1, 4))}
    if rng.random() < 0.5:
        options["weights"] = rng.integers(1, 5, m) if rng.random() < 0.5 else rng.random(m)
    if rng.random() < 0.5:
        options["groups"] = [[0, 1], [2, 3, 4]]
    if rng.random() < 0.3:
        options["exactly_one"] = [[5, 6]]
    if rng.random() < 0.5:
        options["costs"] = rng.integers(1, 4, n).astype(float)
    sense = "fix" if rng.random() < 0.7 else "min"
    if sense == "fix":
        if rng.random() < 0.3:
            options["budget"] = float(rng.integers(4, 9))
        else:
            options["cameras"] = int(rng.integers(1, 5))
        if rng.random() < 0.2:
            options["penalty"] = 0.5
    else:
        options["k"] = 1
        if rng.random() < 0.5:
            options["coverage"] = 0.7
    problem = Problem.from_coverage(values, sense, **options)
    return problem.drop_unreachable() if sense == "min" else problem


# ---------------------------------------------------------------------------- registry


def test_the_approximate_solvers_are_registered_and_available():
    assert set(APPROXIMATE) <= set(solvers.registered())
    status = solvers.available()
    for name in APPROXIMATE:
        assert status[name] == (True, "")


# ---------------------------------------------------------------------------- kernels


@pytest.mark.parametrize("seed", range(4))
def test_move_delta_equals_recomputation(seed):
    rng = np.random.default_rng(seed)
    values = rng.random((60, 10)) * (rng.random((60, 10)) < 0.4)
    values[values > 0.5] = 1.0
    problem = Problem.from_coverage(values, "fix", k=2, weights=rng.random(60), cameras=5)
    model = cov.CoverageModel.of(problem)
    scoring = model.scoring(problem)
    for _ in range(30):
        chosen = rng.choice(10, size=4, replace=False)
        counts = cov.column_counts(*model.columns, chosen, model.n_targets)
        out = int(rng.choice([*chosen, -1]))
        into = int(rng.choice([*np.setdiff1d(np.arange(10), chosen), -1]))
        after = [c for c in chosen if c != out] + ([into] if into >= 0 else [])
        expected = problem.covered_weight(after) - problem.covered_weight(chosen)
        delta = cov.move_delta(out, into, counts, scoring.row_value, model.threshold,
                               *model.columns)
        assert delta == pytest.approx(expected, abs=1e-9)
        if into >= 0:
            gain = cov.addition_delta(into, counts, scoring.row_value, model.threshold,
                                      *model.columns)
            assert gain == pytest.approx(problem.covered_weight([*chosen, into])
                                         - problem.covered_weight(chosen), abs=1e-9)


@pytest.mark.parametrize("name", ["fix-budget-exactly-one", "fix-penalty-k2-forced",
                                  "fix-fractional", "min-coverage-weights"])
def test_chain_bookkeeping_stays_exact(name):
    """After many accepted moves the incremental counts, sums and group loads equal a fresh
    evaluation, and the chain never left the packing constraints."""
    problem = instance(name)
    placement = start_placement(problem, "random", 0, 0)
    chain = Chain(problem, placement, cov.new_rng(3))
    chain.run(20_000, 1e9, Clock(None), [])
    state, model = chain.state, chain.model
    current = state.placement()
    fresh = cov.State.of(model, chain.scoring, current)
    np.testing.assert_allclose(state.counts, fresh.counts, atol=1e-9)
    np.testing.assert_allclose(state.sums, fresh.sums, atol=1e-9)
    np.testing.assert_array_equal(state.occupancy, fresh.occupancy)
    assert chain.accepted > 100
    reasons = problem.is_feasible(current).reasons
    packing_broken = [r for r in reasons if "seen fewer" not in r and "coverage p" not in r]
    assert not packing_broken


def test_swap_gains_stay_exact():
    problem = instance("fix-k2-groups")
    model = cov.CoverageModel.of(problem)
    scoring = model.scoring(problem)
    placement, moves, stopped = local_search(problem, np.array([0, 2, 4]), Clock(None))
    assert moves > 0 and stopped is None
    state = cov.State.of(model, scoring, placement)
    gains = swap_module.exact_gains(state.counts, scoring.row_value, model.threshold,
                                    *model.columns)
    for candidate in np.flatnonzero(~state.chosen):
        expected = problem.covered_weight([*placement, candidate]) - \
            problem.covered_weight(placement)
        assert gains[candidate] == pytest.approx(expected, abs=1e-9)


# ---------------------------------------------------------------------------- greedy


@pytest.mark.parametrize("name", sorted(INSTANCES))
def test_lazy_greedy_equals_plain_greedy_on_conformance_instances(name):
    problem = instance(name)
    lazy = solvers.solve(problem, "greedy", lazy=True)
    plain = solvers.solve(problem, "greedy", lazy=False)
    np.testing.assert_array_equal(lazy.chosen, plain.chosen)
    assert lazy.info["order"] == plain.info["order"]
    assert lazy.info["evaluations"] <= plain.info["evaluations"]


@pytest.mark.parametrize("seed", range(40))
def test_lazy_greedy_equals_plain_greedy_on_random_problems(seed):
    problem = random_problem(seed)
    lazy = greedy_placement(problem, lazy=True)
    plain = greedy_placement(problem, lazy=False)
    assert lazy.order == plain.order
    assert lazy.evaluations <= plain.evaluations


def test_lazy_greedy_saves_evaluations_on_a_larger_problem():
    rng = np.random.default_rng(0)
    problem = Problem.from_coverage(random_coverage(rng, 3000, 400, 0.02), "fix", k=2,
                                    cameras=40)
    lazy, plain = greedy_placement(problem, lazy=True), greedy_placement(problem, lazy=False)
    assert lazy.order == plain.order
    assert lazy.evaluations * 4 < plain.evaluations


def test_greedy_takes_the_largest_k_split_gain_first():
    # Sample 0..3 seen by candidate 0; 4..5 by candidate 1 twice-weighted; k = 2: the first
    # pick is the largest Σ ρ min(c, k) increase, ties to the lower index.
    matrix = np.zeros((6, 3))
    matrix[0:4, 0] = 1
    matrix[4:6, 1] = 1
    matrix[0:4, 2] = 1
    problem = Problem.from_coverage(matrix, "fix", k=2, cameras=2,
                                    weights=[1, 1, 1, 1, 2.5, 2.5])
    run = greedy_placement(problem, lazy=True)
    assert run.order == [1, 0]  # 5 > 4 = 4 (index 0 before 2 on the tie)
    run = greedy_placement(problem.replace(cameras=3), lazy=True)
    assert run.order == [1, 0, 2]


def test_greedy_ranks_by_cost_benefit_with_a_budget():
    matrix = np.zeros((10, 2))
    matrix[:, 0] = 1  # 10 samples for cost 10
    matrix[:6, 1] = 1  # 6 samples for cost 2 → better ratio
    problem = Problem.from_coverage(matrix, "fix", k=1, budget=10, costs=[10, 2])
    assert greedy_placement(problem).order == [1]
    assert greedy_placement(problem, cost_benefit=False).order == [0]


@pytest.mark.parametrize("name", ["fix-k1", "fix-fractional"])
def test_greedy_bound_for_k1(name):
    problem, best = instance(name), optimum(name)
    result = solvers.solve(problem, "greedy")
    assert result.objective >= (1 - 1 / math.e) * best - 1e-9
    if name == "fix-k1":
        assert result.bound is not None and result.bound >= best
        assert result.bound == pytest.approx(math.floor(result.objective / (1 - 1 / math.e)))
    else:
        assert result.bound is None  # fractional coverage: no guarantee


def test_greedy_matroid_bound_with_disjoint_groups():
    rng = np.random.default_rng(4)
    problem = Problem.from_coverage(random_coverage(rng, 40, 12, 0.25), "fix", k=1, cameras=4,
                                    groups=np.repeat(np.arange(6), 2))
    result = solvers.solve(problem, "greedy")
    assert result.bound == pytest.approx(2 * result.objective)
    assert result.bound >= brute_force(problem).value


def test_greedy_has_no_bound_for_k2():
    assert solvers.solve(instance("fix-k2-groups"), "greedy").bound is None


@pytest.mark.parametrize("name", ["min-k1-costs", "min-k2-groups", "min-coverage-weights",
                                  "min-k2-exactly-one-forced"])
def test_greedy_min_meets_the_requirement_and_needs_every_camera(name):
    problem = instance(name)
    result = solvers.solve(problem, "greedy")
    assert problem.is_feasible(result.chosen)
    forced = set(problem.forced_in.tolist()) | set(np.flatnonzero(
        np.asarray(problem.exactly_one.sum(axis=0)).ravel() > 0).tolist())
    for candidate in result.chosen:
        if candidate in forced:
            continue
        rest = result.chosen[result.chosen != candidate]
        assert not problem.is_feasible(rest), f"camera {candidate} is redundant"


def test_greedy_serves_exactly_one_groups_even_without_gain():
    matrix = np.zeros((4, 4))
    matrix[:, 0] = 1
    problem = Problem.from_coverage(matrix, "fix", k=1, cameras=2, exactly_one=[[2, 3]])
    result = solvers.solve(problem, "greedy")
    assert problem.is_feasible(result.chosen)
    assert result.chosen.tolist() == [0, 2]


def test_greedy_with_a_penalty_returns_its_best_prefix():
    problem = instance("fix-penalty-k2-forced")
    run = greedy_placement(problem)
    value = problem.objective(run.chosen)
    forced = problem.forced_in.size
    full = greedy_placement(problem.replace(penalty=0.0))
    for length in range(forced, len(full.order) + 1):
        assert value >= problem.objective(full.order[:length]) - 1e-9


def test_greedy_max_iterations_stops_early():
    problem = instance("fix-k1")
    result = solvers.solve(problem, "greedy", max_iterations=1)
    assert result.chosen.size == 1 and result.message == "stopped at max_iterations"
    assert result.bound is None


# ---------------------------------------------------------------------------- swap


@pytest.mark.parametrize("name", ["fix-k1", "fix-k2-groups", "fix-budget-exactly-one"])
@pytest.mark.parametrize("seed", [0, 1])
def test_swap_ends_in_a_1_exchange_local_optimum(name, seed):
    problem = instance(name)
    result = solvers.solve(problem, "swap", seed=seed)
    base = result.objective
    chosen = list(result.chosen)
    for out in chosen:
        for into in range(problem.n_candidates):
            if into in chosen:
                continue
            moved = [c for c in chosen if c != out] + [into]
            if problem.is_feasible(moved):
                assert problem.objective(moved) <= base + 1e-9


def test_swap_from_greedy_is_at_least_greedy():
    problem = instance("fix-k2-groups")
    greedy = solvers.solve(problem, "greedy")
    swap = solvers.solve(problem, "swap", start="greedy")
    assert swap.objective >= greedy.objective - 1e-12


def test_swap_max_iterations_and_restarts():
    problem = instance("fix-k2-groups")
    one = solvers.solve(problem, "swap", seed=3, max_iterations=1)
    assert one.info["moves"] <= 1
    many = solvers.solve(problem, "swap", seed=3, restarts=4)
    assert many.info["descents"] == 4
    assert many.objective >= solvers.solve(problem, "swap", seed=3).objective


# ---------------------------------------------------------------------------- marginal


def test_marginal_probabilities_follow_single_camera_coverage():
    problem = instance("fix-k1")
    probability = marginal_probabilities(problem)
    coverage = problem.matrix.T @ problem.weights
    np.testing.assert_allclose(probability, coverage / coverage.sum())


def test_marginal_more_draws_are_never_worse():
    problem = instance("fix-k2-groups")
    few = solvers.solve(problem, "marginal", seed=5, draws=20)
    many = solvers.solve(problem, "marginal", seed=5, draws=400)
    assert many.objective >= few.objective
    assert many.info["draws"] == 400


def test_marginal_draws_follow_the_marginal_distribution():
    # One camera per draw, no groups: the first pick of the Gumbel-top-k order is a draw ∝ P.
    matrix = np.zeros((10, 4))
    for column, seen in enumerate([1, 2, 3, 4]):
        matrix[:seen, column] = 1
    problem = Problem.from_coverage(matrix, "fix", k=1, cameras=1)
    model = cov.CoverageModel.of(problem)
    scoring = model.scoring(problem)
    base = cov.State.of(model, scoring, np.zeros(0, np.int64))
    log_p = np.log(marginal_probabilities(problem))
    orders = marginal_module.marginal_orders(log_p, 4000, np.random.default_rng(0))
    picks = np.zeros(4)
    for order in orders:
        chosen = np.zeros(4, bool)
        marginal_module.marginal_draws(order[None], log_p, base.counts, base.sizes, base.sums,
                           base.occupancy, base.chosen, chosen, np.zeros(3), np.zeros((4, 2)),
                           model.columns, model.packing, scoring.as_tuple(), model.threshold)
        picks[np.flatnonzero(chosen)] += 1
    np.testing.assert_allclose(picks / picks.sum(), [0.1, 0.2, 0.3, 0.4], atol=0.03)


# ---------------------------------------------------------------------------- metropolis


def test_metropolis_at_zero_temperature_never_accepts_a_worse_placement():
    problem = instance("fix-k2-groups")
    chain = Chain(problem, start_placement(problem, "random", 1, 0), cov.new_rng(1))
    score = chain.scoring.score(chain.state.sums[0], chain.state.sums[2])
    for _ in range(50):
        chain.run(40, 0.0, Clock(None), [])
        now = chain.scoring.score(chain.state.sums[0], chain.state.sums[2])
        assert now >= score - 1e-12
        score = now


def test_metropolis_at_infinite_temperature_accepts_every_valid_proposal():
    problem = instance("fix-k1")
    chain = Chain(problem, start_placement(problem, "random", 0, 0), cov.new_rng(0))
    chain.run(5000, 1e12, Clock(None), [])
    assert chain.accepted == chain.proposals > 0


def test_metropolis_keeps_the_camera_count_for_plain_fix():
    problem = instance("fix-k1")
    chain = Chain(problem, start_placement(problem, "random", 0, 0), cov.new_rng(0))
    assert chain.state.sizes[1] == problem.cameras
    chain.run(5000, 5.0, Clock(None), [])
    assert chain.state.sizes[1] == problem.cameras


def test_neighbourhoods_are_the_candidates_sharing_most_samples():
    problem = instance("fix-k1")
    model = cov.CoverageModel.of(problem)
    ptr, idx = model.neighbours(3)
    a = (problem.matrix != 0).astype(float)
    shared = (a.T @ a).toarray()
    np.fill_diagonal(shared, -1)
    for candidate in range(problem.n_candidates):
        picked = idx[ptr[candidate]:ptr[candidate + 1]]
        assert candidate not in picked
        assert len(picked) == 3
        assert shared[candidate, picked].min() >= np.sort(shared[candidate])[-3]
    result = solvers.solve(problem, "metropolis", neighbourhood=3, max_iterations=MOVES)
    assert problem.is_feasible(result.chosen)


@pytest.mark.parametrize("name", ["fix-k1", "fix-k2-groups", "fix-budget-exactly-one",
                                  "fix-penalty-k2-forced", "min-k1-costs"])
def test_metropolis_finds_the_optimum_of_small_instances(name):
    result = solvers.solve(instance(name), "metropolis", seed=0, max_iterations=MOVES)
    assert result.objective == pytest.approx(optimum(name), abs=1e-9)


# ---------------------------------------------------------------------------- annealing


@pytest.mark.parametrize("cooling", ["geometric", "logarithmic", "linear"])
def test_temperature_schedules_run_from_initial_to_final(cooling):
    schedule = temperature_schedule(40.0, 0.2, cooling, 0.9)
    assert schedule[0] == pytest.approx(40.0)
    assert schedule[-1] == pytest.approx(0.2)
    assert np.all(np.diff(schedule) < 0)
    assert schedule.size == math.ceil(math.log(0.2 / 40) / math.log(0.9)) + 1


def test_logarithmic_cooling_is_slow_at_the_end():
    geometric = temperature_schedule(40.0, 0.2, "geometric", 0.9)
    logarithmic = temperature_schedule(40.0, 0.2, "logarithmic", 0.9)
    assert logarithmic[1] < geometric[1]  # drops fast first ...
    assert logarithmic[-2] / logarithmic[-1] < geometric[-2] / geometric[-1]  # ... slowly last


@pytest.mark.parametrize("name", sorted(set(INSTANCES) - {"min-infeasible"}))
@pytest.mark.parametrize("seed", [0, 1])
def test_annealing_reaches_the_brute_force_optimum(name, seed):
    problem = instance(name)
    result = solvers.solve(problem, "annealing", seed=seed, max_iterations=MOVES)
    assert problem.is_feasible(result.chosen)
    assert result.objective == pytest.approx(optimum(name), abs=1e-9)


@pytest.mark.parametrize("cooling", ["logarithmic", "linear"])
def test_annealing_cooling_options_reach_the_optimum(cooling):
    result = solvers.solve(instance("fix-k2-groups"), "annealing", cooling=cooling,
                           max_iterations=MOVES)
    assert result.objective == pytest.approx(optimum("fix-k2-groups"))


def test_annealing_from_greedy_is_at_least_greedy_and_reports_its_schedule():
    problem = instance("min-k2-exactly-one-forced")
    greedy = solvers.solve(problem, "greedy")
    result = solvers.solve(problem, "annealing", start="greedy", max_iterations=MOVES)
    assert result.objective <= greedy.objective + 1e-9
    info = result.info
    assert info["initial_temperature"] > info["final_temperature"] > 0
    assert info["restarts"] == 5 and info["stages"] >= 2


@pytest.mark.parametrize("solver", ["metropolis", "annealing"])
def test_max_iterations_bounds_the_proposals(solver):
    result = solvers.solve(instance("fix-k2-groups"), solver, max_iterations=5000)
    assert 0 < result.info["moves"] <= 5000


@pytest.mark.parametrize("solver", ["metropolis", "annealing", "marginal"])
def test_time_limit_stops_with_the_best_placement(solver):
    rng = np.random.default_rng(1)
    problem = Problem.from_coverage(random_coverage(rng, 800, 60, 0.1), "fix", k=2, cameras=6)
    options = {"marginal": {"draws": 10**7}, "metropolis": {"moves": 10**9},
               "annealing": {"steps_per_temperature": 10**7}}[solver]
    result = solvers.solve(problem, solver, time_limit=0.2, **options)
    assert result.status == "time_limit"
    assert result.seconds < 0.2 + 0.25
    assert problem.is_feasible(result.chosen)
    assert result.objective == max(value for _, value, _ in result.trace)


# ---------------------------------------------------------------------------- all solvers


@pytest.mark.parametrize("solver", APPROXIMATE)
def test_traces_are_timed_and_improving(solver):
    problem = instance("fix-k2-groups")
    options = {} if solver in ("greedy", "swap", "marginal") else {"max_iterations": MOVES}
    result = solvers.solve(problem, solver, seed=2, **options)
    seconds = [row[0] for row in result.trace]
    values = [row[1] for row in result.trace if row[1] is not None]
    assert seconds == sorted(seconds) and seconds[-1] <= result.seconds
    assert values == sorted(values) and values[-1] == pytest.approx(result.objective)


@pytest.mark.parametrize("solver", ["swap", "metropolis", "annealing", "marginal"])
def test_different_seeds_explore_differently_but_each_is_reproducible(solver):
    problem = Problem.from_coverage(random_coverage(np.random.default_rng(2), 300, 40, 0.1),
                                    "fix", k=2, cameras=5)
    options = {} if solver in ("swap", "marginal") else {"max_iterations": 20_000}
    runs = [solvers.solve(problem, solver, seed=seed, **options) for seed in (0, 0, 1, 2, 3)]
    np.testing.assert_array_equal(runs[0].chosen, runs[1].chosen)
    assert len({tuple(r.chosen) for r in runs[1:]}) > 1 or solver == "annealing"


def test_empty_and_degenerate_problems():
    empty = Problem.from_coverage(sp.csr_matrix((5, 3)), "fix", k=1, cameras=2)
    none = Problem.from_coverage(np.ones((4, 3)), "fix", k=1, cameras=0)
    for problem in (empty, none):
        for solver in APPROXIMATE:
            result = solvers.solve(problem, solver, seed=0, **(
                {"max_iterations": 1000} if solver in ("metropolis", "annealing") else {}))
            assert problem.is_feasible(result.chosen)
            assert result.objective == 0.0
