"""MIN out of core: greedy (and auto, which runs it) solves a sharded matrix to exactly the
in-memory placement, objective and status — p < 1 and p = 1, k = 1 and 2, the studies'
location groups, shards of several candidates and shards cut in target blocks; the
reachability bound, the infeasibility proof, `drop_unreachable` and the prune's removal
deltas streamed, equal to the in-memory ones."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from shard_support import StopsAfter
from solver_instances import random_coverage

import camplan
from camplan import interrupt
from camplan.problems import Problem, UnreachableSamplesError
from camplan.problems.columns import CsrColumns
from camplan.solvers import solve
from camplan.solvers._coverage import CoverageModel
from camplan.solvers._gains import MemoryColumns, StreamedColumns
from camplan.solvers.auto import OUT_OF_CORE_NOTE

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ["lab", "shop_dxf", "hallway"]
#: Shard layouts (pairs per tile, by study): tiles of several candidates (location groups
#: span tiles), and tiles of one candidate × a block of targets (columns span several shards).
LAYOUTS = {"wide": {"lab": 40_000, "shop_dxf": 40_000, "hallway": 40_000},
           "tall": {"lab": 1_000, "shop_dxf": 300, "hallway": 500}}
#: (k, coverage, drop_unreachable, location groups): p < 1, and p = 1 once the unreachable
#: samples are dropped — with one camera per location greedy gets stuck there (status
#: "error", in memory as out of core; so on shop_dxf at k = 2, p = 0.9), without it reaches
#: p = 1.
CASES = [(1, 0.5, False, True), (2, 0.9, False, True), (1, 1.0, True, True),
         (2, 1.0, True, True), (1, 1.0, True, False), (2, 1.0, True, False)]


@functools.cache
def study(name: str):
    return camplan.load_study(ROOT / "environments" / f"{name}.yaml")


@functools.cache
def in_memory(name: str):
    return study(name).visibility(progress=False, workers=1)


@pytest.fixture(scope="module")
def sharded(tmp_path_factory):
    """(study name, layout) → its sharded matrix, built once."""
    built = {}

    def get(name: str, layout: str):
        if (name, layout) not in built:
            folder = tmp_path_factory.mktemp(f"{name}_{layout}")
            built[name, layout] = study(name).visibility(
                progress=False, workers=1, shard_dir=folder, tile_pairs=LAYOUTS[layout][name])
        return built[name, layout]

    return get


def _problems(name: str, matrix, k: int, coverage: float, drop: bool, grouped: bool = True):
    options = {} if grouped else {"groups": None}
    problem = study(name).problem(matrix, sense="min", k=k, coverage=coverage, **options)
    return problem.drop_unreachable() if drop else problem


@functools.cache
def _greedy_in_memory(name: str, k: int, coverage: float, drop: bool, grouped: bool = True):
    return solve(_problems(name, in_memory(name), k, coverage, drop, grouped), "greedy")


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
@pytest.mark.parametrize(("k", "coverage", "drop", "grouped"), CASES)
@pytest.mark.parametrize("name", STUDIES)
def test_min_out_of_core_is_the_in_memory_answer(sharded, name, k, coverage, drop, grouped,
                                                 layout):
    shards = sharded(name, layout)
    problem = _problems(name, shards, k, coverage, drop, grouped)
    assert problem.out_of_core and (problem.groups.shape[0] > 0) == grouped
    if layout == "tall":
        ranges = {(s["cam_lo"], s["cam_hi"]) for s in shards.manifest["shards"]}
        assert len(ranges) < len(shards.manifest["shards"])  # columns cut in target blocks
    expected = _greedy_in_memory(name, k, coverage, drop, grouped)
    if not grouped:  # p = 1 reached
        assert expected.status == "feasible"
    streamed = solve(problem, "greedy")
    np.testing.assert_array_equal(streamed.chosen, expected.chosen)
    assert streamed.objective == expected.objective and streamed.status == expected.status
    assert streamed.info["order"] == expected.info["order"]
    assert streamed.info["blocks_read"] > 0 and expected.info["blocks_read"] == 0
    if expected.status == "feasible":
        assert problem.is_feasible(streamed.chosen)
    # auto runs greedy out of core and says so
    auto = solve(problem, "auto")
    assert auto.objective == expected.objective
    if expected.has_placement:  # else greedy's infeasible attempt is no answer of auto's
        np.testing.assert_array_equal(auto.chosen, expected.chosen)
    assert (auto.solver, auto.info["members"], auto.status) == ("auto", "greedy",
                                                                 expected.status)
    assert auto.info["out_of_core"] == OUT_OF_CORE_NOTE and "greedy" in auto.message
    assert auto.info["blocks_read"] == streamed.info["blocks_read"] > 0  # greedy's reading


def test_the_prune_removes_the_same_cameras_out_of_core(sharded):
    """The case that pruned too much when the removal deltas read the (empty) in-memory
    columns: the prune removes cameras, the same ones, and the requirement still holds."""
    for name, k, coverage in (("lab", 2, 0.5), ("lab", 2, 0.9), ("shop_dxf", 2, 0.8),
                              ("hallway", 2, 0.9)):
        for layout in LAYOUTS:
            problem = _problems(name, sharded(name, layout), k, coverage, False)
            kept = solve(problem, "greedy", prune=False)
            pruned = solve(problem, "greedy")
            expected = _greedy_in_memory(name, k, coverage, False)
            np.testing.assert_array_equal(pruned.chosen, expected.chosen)
            assert pruned.chosen.size < kept.chosen.size
            fraction = problem.covered_weight(pruned.chosen) / problem.weights.sum()
            assert fraction >= coverage and problem.is_feasible(pruned.chosen)


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_streamed_removal_deltas_equal_the_in_memory_ones_bit_for_bit(sharded, layout):
    """Fractional weights, so that a column split over target blocks must carry its running
    sum from block to block to give the same float."""
    weights = np.random.default_rng(3).random(in_memory("lab").matrix.shape[0]) + 0.1
    memory = _problems("lab", in_memory("lab"), 2, 0.8, False).replace(weights=weights)
    streamed = _problems("lab", sharded("lab", layout), 2, 0.8, False).replace(weights=weights)
    chosen = np.random.default_rng(4).choice(memory.n_candidates, 60, replace=False)
    readers = []
    for problem, kind in ((memory, MemoryColumns), (streamed, StreamedColumns)):
        model = CoverageModel.of(problem)
        row_value = model.scoring(problem).row_value
        reader = (kind(model, row_value) if kind is MemoryColumns
                  else kind(model, row_value, problem.matrix))
        counts = np.zeros(problem.n_targets)
        covered = [reader.apply(int(c), 1.0, counts) for c in chosen]
        readers.append((reader, counts, covered))
    (memory_reader, memory_counts, memory_covered), (reader, counts, covered) = readers
    assert covered == memory_covered
    np.testing.assert_array_equal(counts, memory_counts)
    deltas = [reader.removal_delta(int(c), counts) for c in chosen]
    assert deltas == [memory_reader.removal_delta(int(c), memory_counts) for c in chosen]
    assert min(deltas) < 0 and reader.blocks_read > 0


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
@pytest.mark.parametrize("name", STUDIES)
def test_reachability_and_the_infeasibility_proof_stream(sharded, name, layout):
    shards = sharded(name, layout)
    for k in (1, 2):
        memory = study(name).problem(in_memory(name), sense="min", k=k, coverage=1.0)
        streamed = study(name).problem(shards, sense="min", k=k, coverage=1.0)
        np.testing.assert_array_equal(streamed.max_coverage(), memory.max_coverage())
        np.testing.assert_array_equal(streamed.unreachable(), memory.unreachable())
        assert streamed.unreachable().size > 0
        dropped, expected = streamed.drop_unreachable(), memory.drop_unreachable()
        assert dropped.out_of_core
        np.testing.assert_array_equal(dropped.target_ids, expected.target_ids)
        np.testing.assert_array_equal(dropped.matrix.row_counts(),
                                      np.diff(expected.matrix.indptr))
        # p above the reachable weight: proven infeasible before any solve, as in memory
        total = memory.weights.sum()
        reachable = 1 - memory.weights[memory.unreachable()].sum() / total
        p = (1 + reachable) / 2
        errors = []
        for problem in (study(name).problem(m, sense="min", k=k, coverage=p)
                        for m in (in_memory(name), shards)):
            for solver in ("greedy", "auto"):
                with pytest.raises(UnreachableSamplesError) as caught:
                    solve(problem, solver)
                errors.append((str(caught.value), caught.value.indices.tolist()))
        assert all(error == errors[0] for error in errors)


def test_a_stop_during_the_streamed_prune_keeps_a_placement_that_meets_the_requirement(
        sharded):
    shards = sharded("lab", "wide")
    problem = _problems("lab", shards, 2, 0.9, False)
    before_prune = solve(problem, "greedy", prune=False)
    full = solve(problem, "greedy")
    # the reachability check reads every shard once, then the greedy's passes: stop at the
    # prune's third read
    reads = len(shards.manifest["shards"]) + before_prune.info["blocks_read"] + 3
    stopping = problem.replace(matrix=StopsAfter(shards, reads))
    try:
        stopped = solve(stopping, "greedy")
    finally:
        interrupt.clear()
    assert stopped.status == "interrupted" and problem.is_feasible(stopped.chosen)
    assert full.chosen.size <= stopped.chosen.size <= before_prune.chosen.size
    assert set(full.chosen) <= set(stopped.chosen) <= set(before_prune.chosen)


@pytest.mark.parametrize("fractional", [False, True])
def test_the_streamed_bound_holds_for_groups_of_scattered_candidates(fractional):
    """Groups whose candidates lie far apart (open across many blocks), overlapping groups
    (a candidate counts in its first), forced-out candidates, blocks of 1–7 candidates × 1–3
    target ranges: the streamed bound is the in-memory one (exactly for 0/1 entries)."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        matrix = random_coverage(rng, 30, 20, 0.3)
        if fractional:
            matrix = matrix.multiply(rng.random(matrix.shape)).tocsr()
        groups = [rng.choice(20, size, replace=False) for size in rng.integers(2, 6, 5)]
        problem = Problem.from_coverage(matrix, "min", k=2, groups=groups,
                                        forced_out=rng.choice(20, 3, replace=False))
        expected = problem.max_coverage()
        for width, row_blocks in ((1, 1), (4, 3), (7, 2), (20, 1)):
            streamed = problem.replace(matrix=CsrColumns(matrix, width, row_blocks))
            got = streamed.max_coverage()
            if fractional:
                np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
            else:
                np.testing.assert_array_equal(got, expected)
            rows = np.flatnonzero(rng.random(30) < 0.7)
            np.testing.assert_array_equal(
                streamed.select_targets(rows).matrix.row_counts(),
                np.diff(problem.select_targets(rows).matrix.indptr))
