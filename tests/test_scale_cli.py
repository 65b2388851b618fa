"""`--workers N` / `--scheduler ADDRESS` on visibility, optimize and evaluate: the same
answers on a real LocalCluster, and bad options rejected with one line and exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from camplan import VisibilityMatrix
from camplan.cli import app

ROOT = Path(__file__).resolve().parents[1]
SQUARE = ROOT / "environments" / "square.yaml"
runner = CliRunner()


@pytest.mark.parametrize("command", ["visibility", "optimize", "evaluate"])
@pytest.mark.parametrize("options, problem", [
    (["--workers", "0"], "--workers: must be at least 1, got 0"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
     "--scheduler: give --workers or --scheduler, not both"),
])
def test_bad_cluster_options_fail_with_one_line(command, options, problem, tmp_path):
    extra = [str(tmp_path / "placement.yaml")] if command == "evaluate" else []
    result = runner.invoke(app, [command, str(SQUARE), *extra, *options,
                                 *(["--out", str(tmp_path / "out")] if command != "visibility"
                                   else [])])
    assert result.exit_code == 2
    assert result.stderr.strip() == f"camplan: {problem}"
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # waits for the 5 s connection timeout
def test_an_unreachable_scheduler_is_bad_input():
    result = runner.invoke(app, ["visibility", str(SQUARE), "--scheduler", "tcp://127.0.0.1:9"])
    assert result.exit_code == 2
    assert result.stderr.startswith("camplan: --scheduler: cannot use the cluster at")
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.slow  # starts a LocalCluster
def test_visibility_on_two_workers_equals_serial(tmp_path):
    """The CLI's own `--workers 2` start-up, end to end. (`optimize` on a cluster, through the
    same `open_cluster`, is test_dask's `--scheduler` run on its module cluster: one cluster
    start fewer.)"""
    serial, cluster = tmp_path / "serial.npz", tmp_path / "cluster.npz"
    assert runner.invoke(app, ["visibility", str(SQUARE), "--save", str(serial)]).exit_code == 0
    result = runner.invoke(app, ["visibility", str(SQUARE), "--save", str(cluster),
                                 "--workers", "2", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["workers"] == 2
    a, b = VisibilityMatrix.load(serial).matrix, VisibilityMatrix.load(cluster).matrix
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_array_equal(a.indptr, b.indptr)
