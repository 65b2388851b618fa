"""stochastic-greedy and randgreedi on a city district: close to lazy greedy's objective,
stochastic greedy with fewer gain evaluations; the surrogate they are guaranteed on; lazy
evaluation inside the samples; and greedy, stochastic-greedy and randgreedi solving from a
sharded matrix read block by block, with the in-memory answer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from shard_support import StopsAfter

import camplan
from camplan import interrupt
from camplan.problems.columns import ShardColumns
from camplan.solvers import solve
from camplan.solvers._coverage import CoverageModel
from camplan.solvers.base import UnsupportedProblemError
from camplan.solvers.randgreedi import surrogate_value
from camplan.solvers.stochastic_greedy import sample_size

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def study():
    return camplan.load_study(ROOT / "environments" / "city" / "city_2.yaml")


@pytest.fixture(scope="module")
def visibility(study):
    return study.visibility(progress=False)


@pytest.fixture(scope="module")
def problem(study, visibility):
    return study.problem(visibility)


@pytest.fixture(scope="module")
def out_of_core(study, tmp_path_factory):
    """city_2 as six shards of about 105 candidates × all targets, read block by block."""
    sharded = study.visibility(progress=False, shard_dir=tmp_path_factory.mktemp("shards"),
                               tile_pairs=2_000_000)
    return study.problem(sharded)


def test_stochastic_greedy_is_close_to_lazy_greedy_with_fewer_evaluations(problem):
    lazy = solve(problem, "greedy")
    plain = solve(problem, "greedy", lazy=False)
    stochastic = solve(problem, "stochastic-greedy", seed=0, epsilon=0.05)
    assert stochastic.status == "feasible" and problem.is_feasible(stochastic.chosen)
    assert stochastic.objective >= 0.95 * lazy.objective
    assert stochastic.info["evaluations"] < plain.info["evaluations"] / 5
    assert stochastic.info["sample_size"] == sample_size(problem.n_candidates, 40, 0.05)


def test_randgreedi_is_close_to_greedy_and_reproducible(problem):
    lazy = solve(problem, "greedy")
    first = solve(problem, "randgreedi", seed=3, parts=4)
    again = solve(problem, "randgreedi", seed=3, parts=4)
    np.testing.assert_array_equal(first.chosen, again.chosen)
    assert problem.is_feasible(first.chosen)
    assert first.objective >= 0.9 * lazy.objective
    assert len(first.info["part_values"]) == 4
    best = max(first.info["part_values"] + [first.info["union_value"]])
    assert surrogate_value(problem, first.chosen) == best


def test_the_surrogate_is_the_objective_for_k_1(problem):
    chosen = solve(problem, "greedy").chosen
    assert problem.k == 1
    assert surrogate_value(problem, chosen) == pytest.approx(problem.objective(chosen))


@pytest.mark.parametrize("epsilon", [0, 1, -0.5, 2])
def test_epsilon_must_lie_in_the_open_unit_interval(problem, epsilon):
    with pytest.raises(ValueError, match="epsilon"):
        solve(problem, "stochastic-greedy", epsilon=epsilon)


def test_lazy_evaluation_in_the_samples_keeps_the_placement_with_fewer_evaluations(problem):
    for epsilon in (0.1, 1e-3):
        lazy = solve(problem, "stochastic-greedy", seed=1, epsilon=epsilon)
        plain = solve(problem, "stochastic-greedy", seed=1, epsilon=epsilon, lazy=False)
        np.testing.assert_array_equal(lazy.chosen, plain.chosen)
        assert lazy.info["evaluations"] < plain.info["evaluations"]
        assert lazy.info["entries"] < plain.info["entries"]
        # every drawn candidate is evaluated once at least (its bound starts at +inf), lazily
        # or not: the evaluations cannot fall below the candidates drawn
        assert lazy.info["distinct_evaluated"] == plain.info["distinct_evaluated"]
        assert lazy.info["distinct_evaluated"] <= lazy.info["evaluations"]


@pytest.mark.parametrize(("solver", "options"), [
    ("greedy", {}), ("stochastic-greedy", {"epsilon": 0.05}),
    ("randgreedi", {"parts": 2})])
def test_an_out_of_core_problem_solves_to_the_in_memory_answer(problem, out_of_core, solver,
                                                               options):
    in_memory = solve(problem, solver, seed=2, **options)
    streamed = solve(out_of_core, solver, seed=2, **options)
    np.testing.assert_array_equal(streamed.chosen, in_memory.chosen)
    assert streamed.objective == in_memory.objective and streamed.status == in_memory.status
    assert streamed.info["blocks_read"] > 0 and in_memory.info["blocks_read"] == 0


def test_an_out_of_core_problem_holds_no_matrix_and_evaluates_by_streaming(problem,
                                                                           out_of_core):
    assert out_of_core.out_of_core and "out_of_core" in out_of_core.features
    assert out_of_core.matrix.nnz == problem.matrix.nnz
    model = CoverageModel.of(out_of_core)
    assert model.col_rows.size == 0 and model.row_cols.size == 0
    chosen = np.random.default_rng(0).choice(problem.n_candidates, 40, replace=False)
    np.testing.assert_array_equal(out_of_core.coverage_counts(chosen),
                                  problem.coverage_counts(chosen))
    assert out_of_core.objective(chosen) == problem.objective(chosen)


def test_solvers_that_need_the_matrix_refuse_an_out_of_core_problem(out_of_core):
    for solver in ("swap", "annealing", "lp"):
        with pytest.raises(UnsupportedProblemError, match="out_of_core"):
            solve(out_of_core, solver)
    minimum = out_of_core.replace(sense="min", cameras=None, coverage=0.5)
    for solver in ("stochastic-greedy", "randgreedi"):  # FIX only, in memory too
        with pytest.raises(UnsupportedProblemError, match="MIN"):
            solve(minimum, solver)


def test_min_out_of_core_on_the_city_is_the_in_memory_answer(problem, out_of_core):
    # (2, 0.5): greedy gets stuck (status "error") with the location groups, here as there
    for k, coverage in ((1, 0.6), (1, 0.7), (2, 0.3), (2, 0.5)):
        streamed = out_of_core.replace(sense="min", cameras=None, k=k, coverage=coverage)
        expected = solve(problem.replace(sense="min", cameras=None, k=k, coverage=coverage),
                         "greedy")
        greedy, auto = solve(streamed, "greedy"), solve(streamed, "auto")
        np.testing.assert_array_equal(greedy.chosen, expected.chosen)
        for result in (greedy, auto):
            assert (result.objective, result.status) == (expected.objective, expected.status)
        if expected.has_placement:
            np.testing.assert_array_equal(auto.chosen, expected.chosen)
        assert auto.info["members"] == "greedy" and auto.info["out_of_core"]


def test_columns_split_over_position_blocks_stream_like_the_csr(study, tmp_path):
    """One candidate per shard and the targets cut in blocks: every column spans several
    shards, and the streamed sums still equal the CSR's."""
    from camplan.visibility import visibility_matrix

    candidates = study.candidates.subset(np.arange(0, 588, 40))
    args = (study.environment, candidates, study.targets)
    sharded = visibility_matrix(*args, progress=False, shard_dir=tmp_path, tile_pairs=8000)
    assert len(sharded.manifest["shards"]) > 2 * len(candidates)
    columns = ShardColumns(sharded, cache_mb=0)  # every block read from disk each time
    csr = sharded.to_visibility().matrix.astype(np.float64)
    vector = np.random.default_rng(1).random(len(candidates))
    np.testing.assert_array_equal(columns @ vector, csr @ vector)
    in_memory = camplan.Problem.from_coverage(csr, "fix", cameras=4)
    streamed = in_memory.replace(matrix=columns)
    for solver in ("greedy", "stochastic-greedy"):
        np.testing.assert_array_equal(solve(streamed, solver, seed=0).chosen,
                                      solve(in_memory, solver, seed=0).chosen)


def test_a_density_threshold_applies_to_shards_as_to_the_csr(study, tmp_path):
    from camplan.visibility import visibility_matrix

    candidates = study.candidates.subset(np.arange(0, 588, 40))
    sharded = visibility_matrix(study.environment, candidates, study.targets, progress=False,
                                shard_dir=tmp_path, tile_pairs=50_000, values="density")
    threshold = float(np.median(sharded.to_visibility().matrix.data))
    streamed = study.problem(sharded, min_density=threshold)
    in_memory = study.problem(sharded.to_visibility(), min_density=threshold)
    assert streamed.out_of_core and 0 < in_memory.matrix.nnz < sharded.nnz
    everything = np.arange(len(candidates))
    np.testing.assert_array_equal(streamed.coverage_counts(everything),
                                  in_memory.coverage_counts(everything))
    with pytest.raises(ValueError, match="values='density'"):
        ShardColumns(visibility_matrix(study.environment, candidates.subset(np.arange(2)),
                                       study.targets, progress=False,
                                       shard_dir=tmp_path / "binary"), min_density=1.0)


@pytest.mark.parametrize("solver", ["greedy", "stochastic-greedy"])
def test_a_stop_in_the_middle_of_a_streamed_pass_returns_the_placement_so_far(
        problem, out_of_core, solver):
    full = solve(problem, solver, seed=0)
    stopping = out_of_core.replace(matrix=StopsAfter(out_of_core.matrix.sharded, reads=40))
    try:
        stopped = solve(stopping, solver, seed=0)
    finally:
        interrupt.clear()
    assert stopped.status == "interrupted" and problem.is_feasible(stopped.chosen)
    assert 0 < stopped.chosen.size < full.chosen.size
    assert set(stopped.chosen) <= set(full.chosen)  # the first additions of the full run
