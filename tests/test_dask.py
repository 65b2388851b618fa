"""On a real 2-worker Dask LocalCluster (worker processes): the matrix, the sharded matrix,
η and greedy's answer equal the serial ones exactly."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

import camplan
from camplan.solvers import solve
from camplan.visibility import ShardedMatrix
from camplan.visibility.cluster import WORKER_ENVIRONMENT_UNSET, client_from_options

ROOT = Path(__file__).resolve().parents[1]
#: read at collection, before any cluster's nanny has set variables in this process
CALLER_ENVIRONMENT = {name: os.environ.get(name) for name in WORKER_ENVIRONMENT_UNSET}


@pytest.fixture(scope="module")
def client():
    with client_from_options(workers=2, memory_limit="1GB") as client:
        client.wait_for_workers(2)
        yield client


@pytest.fixture(scope="module")
def study():
    return camplan.load_study(ROOT / "environments" / "lab.yaml")


@pytest.fixture(scope="module")
def serial(study):
    return study.visibility(backend="embree", progress=False, workers=1)


def assert_same(a, b):
    assert a.shape == b.shape
    for x, y in ((a.indptr, b.indptr), (a.indices, b.indices), (a.data, b.data)):
        assert x.dtype == y.dtype
        np.testing.assert_array_equal(x, y)


def _worker_settings() -> tuple:
    import dask

    return ({name: os.environ.get(name) for name in WORKER_ENVIRONMENT_UNSET},
            dask.config.get("distributed.worker.profile.enabled"))


def test_local_cluster_workers_run_without_profiler_and_with_the_callers_malloc(client):
    # not Dask's MALLOC_TRIM_THRESHOLD_=65536, which turns off glibc's adaptive mmap
    # threshold (a page fault for every page of every array above 128 KiB)
    for environment, profiling in client.run(_worker_settings).values():
        assert environment == CALLER_ENVIRONMENT
        assert profiling is False


def test_matrix_on_the_cluster_equals_serial(client, study, serial):
    vm = study.visibility(backend="embree", progress=False, client=client, tile_pairs=40_000)
    assert vm.stats.chunks > 10 and vm.stats.workers == 2
    assert_same(vm.matrix, serial.matrix)
    assert vm.stats.segments_cast == serial.stats.segments_cast


def test_sharded_matrix_on_the_cluster_equals_serial_and_greedy_solves_it(
        client, study, serial, tmp_path):
    sharded = study.visibility(backend="embree", progress=False, client=client,
                               tile_pairs=40_000, shard_dir=tmp_path / "shards")
    assert isinstance(sharded, ShardedMatrix)
    assert sharded.stats.bytes_returned == 0  # blocks stayed on the workers' disk side
    shards = sharded.manifest["shards"]
    assert len(shards) == sharded.stats.chunks and max(s["nnz"] for s in shards) < sharded.nnz / 4
    np.testing.assert_array_equal(sharded.times_seen(), serial.times_seen())
    reread = ShardedMatrix(tmp_path / "shards").to_visibility()
    assert_same(reread.matrix, serial.matrix)
    fixed = solve(study.problem(reread), "greedy", seed=0)
    expected = solve(study.problem(serial), "greedy", seed=0)
    np.testing.assert_array_equal(fixed.chosen, expected.chosen)
    assert fixed.objective == expected.objective


def _contexts_held(dask_worker) -> int:
    from camplan.visibility.tiles import BuildContext

    return sum(isinstance(value, BuildContext) for value in dask_worker.data.values())


@pytest.mark.parametrize("sharded", [False, True])
def test_tasks_carry_one_span_of_the_targets_and_release_it(client, study, serial, tmp_path,
                                                            monkeypatch, sharded):
    """With spans of about 500 target samples, every task's context is the scene and its
    span alone, the span is scattered when its first task is submitted and released after
    its last, span after span: the matrix is the serial one, and no context stays behind on
    the workers."""
    from camplan.visibility import cluster, tiles
    from camplan.visibility.tiles import BuildContext

    monkeypatch.setattr(tiles, "SPAN_SAMPLES", 500)
    sent, live, most_live = [], set(), [0]
    scatter, cancel = client.scatter, client.cancel

    def spy_scatter(data, **options):
        future = scatter(data, **options)
        if isinstance(data, BuildContext) and data.part == "targets":
            sent.append(len(data.targets))
            live.add(future.key)
            most_live[0] = max(most_live[0], len(live))
        return future

    def spy_cancel(futures, **options):
        for future in futures if isinstance(futures, list) else [futures]:
            live.discard(future.key)
        return cancel(futures, **options)

    monkeypatch.setattr(client, "scatter", spy_scatter)
    monkeypatch.setattr(client, "cancel", spy_cancel)
    shard_dir = tmp_path / "shards" if sharded else None
    vm = study.visibility(backend="embree", progress=False, client=client, shard_dir=shard_dir)
    monkeypatch.undo()
    if sharded:
        vm = vm.to_visibility()
    assert_same(vm.matrix, serial.matrix)
    per_position = np.diff(study.targets.position_offsets).max()  # spans end at a position
    assert len(sent) > 5 and max(sent) < 500 + per_position
    assert sum(sent) == len(study.targets)
    assert not live  # each span released once its tasks were done
    assert most_live[0] <= 1 + cluster.IN_FLIGHT_PER_WORKER * 2  # span by span, not all at once
    # releasing is a message to the scheduler, which then tells the workers: wait for it
    deadline = time.monotonic() + 120
    while sum(client.run(_contexts_held).values()) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert sum(client.run(_contexts_held).values()) == 0


def test_greedy_from_a_cluster_matrix_equals_serial(client, study, serial):
    vm = study.visibility(backend="embree", progress=False, client=client)
    ours = solve(study.problem(vm), "greedy", seed=0)
    theirs = solve(study.problem(serial), "greedy", seed=0)
    np.testing.assert_array_equal(ours.chosen, theirs.chosen)


def test_monte_carlo_on_the_cluster_equals_serial_and_threads(client, study):
    placement = solve(study.problem(study.visibility(progress=False)), "greedy", seed=0)
    options = dict(samples=3_000, seed=7, batch_size=700, progress=False)
    serial = camplan.monte_carlo(study, placement, workers=1, **options)
    threads = camplan.monte_carlo(study, placement, workers=2, **options)
    cluster = camplan.monte_carlo(study, placement, client=client, **options)
    for other in (threads, cluster):
        assert other.eta == serial.eta
        np.testing.assert_array_equal(other.per_camera, serial.per_camera)
        np.testing.assert_array_equal(other.map.counts, serial.map.counts)
    assert 0 < serial.eta < 1


def test_randgreedi_on_the_cluster_equals_serial(client, study, serial):
    problem = study.problem(serial)  # FIX, m = 7, k = 2
    assert problem.sense == "fix"
    here = solve(problem, "randgreedi", seed=5, parts=2)
    there = solve(problem, "randgreedi", seed=5, parts=2, client=client)
    np.testing.assert_array_equal(here.chosen, there.chosen)
    assert here.objective == there.objective


def test_cli_on_an_existing_scheduler(client, serial, tmp_path):
    import json

    from typer.testing import CliRunner

    from camplan.cli import app

    saved = tmp_path / "m.npz"
    result = CliRunner().invoke(app, ["visibility", str(ROOT / "environments" / "lab.yaml"),
                                      "--scheduler", client.scheduler.address, "--json",
                                      "--save", str(saved)])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["workers"] == 2
    assert_same(camplan.VisibilityMatrix.load(saved).matrix, serial.matrix)


def test_optimize_on_an_existing_scheduler_equals_serial(client, tmp_path):
    """`optimize` builds the matrix and estimates η on the cluster: the same cameras and η as
    the serial run (the `--workers N` start-up itself is test_scale_cli's)."""
    import json

    from typer.testing import CliRunner

    from camplan.cli import app

    square = ROOT / "environments" / "square.yaml"
    answers = []
    for options in ([], ["--scheduler", client.scheduler.address]):
        out = tmp_path / f"opt{len(options)}"
        result = CliRunner().invoke(app, ["optimize", str(square), "--solver", "greedy",
                                          "--samples", "2000", "--out", str(out), "--json",
                                          *options])
        assert result.exit_code == 0, result.output
        summary = json.loads(result.stdout)
        answers.append((summary["chosen"], summary["eta"]))
    assert answers[0] == answers[1]
