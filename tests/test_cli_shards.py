"""`camplan visibility --shards DIR` and `camplan optimize --matrix DIR`: a matrix written and
solved out of core from the command line gives the in-memory answers; bad uses fail with one
line and exit 2, writing nothing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

import camplan
from camplan import VisibilityMatrix
from camplan.cli import app
from camplan.suspicious import problem_warnings
from camplan.visibility import ShardedMatrix

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "environments" / "lab.yaml"
SHOP = ROOT / "environments" / "shop_dxf.yaml"  # a MIN study: coverage p = 0.9, k = 1
runner = CliRunner()


def _json(args: list[str]) -> dict:
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_shards_from_the_cli_hold_the_in_memory_matrix_and_optimize_solves_them(tmp_path):
    shards, saved = tmp_path / "shards", tmp_path / "m.npz"
    in_memory = _json(["visibility", str(LAB), "--save", str(saved)])
    sharded = _json(["visibility", str(LAB), "--shards", str(shards),
                     "--plot", str(tmp_path / "cov.png")])
    for key in ("targets", "candidates", "nonzeros", "unseen_targets", "segments_cast"):
        assert sharded[key] == in_memory[key], key
    assert (tmp_path / "cov.png").stat().st_size > 0
    a, b = ShardedMatrix(shards).to_visibility().matrix, VisibilityMatrix.load(saved).matrix
    for x, y in ((a.indptr, b.indptr), (a.indices, b.indices), (a.data, b.data)):
        np.testing.assert_array_equal(x, y)
    # the default solver (auto) solves out of core with greedy: the in-memory greedy answer
    ours = _json(["optimize", str(LAB), "--matrix", str(shards), "--out", str(tmp_path / "a"),
                  "--samples", "2000"])
    theirs = _json(["optimize", str(LAB), "--matrix", str(saved), "--solver", "greedy",
                    "--out", str(tmp_path / "b"), "--samples", "2000"])
    assert ours["solver"] == "auto" and ours["problem"].endswith("out_of_core)")
    assert ours["chosen"] == theirs["chosen"] and ours["objective"] == theirs["objective"]
    assert ours["eta"] == theirs["eta"]
    assert (tmp_path / "a" / "placement.yaml").exists()
    # a second build replaces the folder as a whole
    again = _json(["visibility", str(LAB), "--shards", str(shards), "--workers", "1"])
    assert again["nonzeros"] == in_memory["nonzeros"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".shards")]


def test_bad_uses_of_shards_fail_with_one_line_and_write_nothing(tmp_path):
    shards = tmp_path / "shards"
    assert runner.invoke(app, ["visibility", str(LAB), "--shards", str(shards)]).exit_code == 0
    listing = sorted(p.name for p in shards.iterdir())
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    not_shards = tmp_path / "empty"
    not_shards.mkdir()
    cases = [
        (["visibility", str(LAB), "--shards", str(foreign)],
         f"--shards: {foreign}: holds 'notes.txt', which is not a result of this command"),
        (["visibility", str(LAB), "--shards", str(shards), "--save", str(tmp_path / "m.npz")],
         "--shards: --save and --shards exclude each other"),
        (["optimize", str(LAB), "--matrix", str(shards), "--solver", "bip",
          "--out", str(tmp_path / "out")],
         "--solver: bip: cannot solve from a shard folder (the matrix stays out of core); "
         "use auto, greedy, randgreedi, stochastic-greedy"),
        (["optimize", str(LAB), "--matrix", str(not_shards), "--out", str(tmp_path / "out")],
         f"--matrix: {not_shards}: manifest.json: not a camplan shard folder"),
    ]
    for args, problem in cases:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        lines = [line for line in result.stderr.splitlines() if "warning" not in line]
        assert len(lines) == 1 and lines[0].startswith(f"camplan: {problem}"), lines
    assert sorted(p.name for p in shards.iterdir()) == listing
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert not (tmp_path / "out").exists() and not (tmp_path / "m.npz").exists()


def test_a_sharded_matrix_counts_and_warns_as_the_in_memory_one(tmp_path):
    study = camplan.load_study(LAB)
    vm = study.visibility(progress=False, workers=1)
    sharded = study.visibility(progress=False, workers=1, shard_dir=tmp_path / "s",
                               tile_pairs=40_000)
    chosen = np.array([0, 5, 5, 40, 200])
    for subset in (None, chosen, np.array([], dtype=np.int64)):
        np.testing.assert_array_equal(sharded.times_seen(subset), vm.times_seen(subset))
    problem, in_memory = study.problem(sharded), study.problem(vm)
    np.testing.assert_array_equal(problem.matrix.row_counts(),
                                  np.diff(in_memory.matrix.tocsr().indptr))
    assert problem_warnings(problem, 7) == problem_warnings(in_memory, 7) != []
    assert sharded.summary()["unseen_targets"] == vm.summary()["unseen_targets"] > 0


def test_optimize_solves_a_min_study_out_of_core_with_the_in_memory_answer(tmp_path):
    shards, saved = tmp_path / "shards", tmp_path / "m.npz"
    # small tiles: the shards split the candidates, as a matrix too large for memory would be
    camplan.load_study(SHOP).visibility(progress=False, workers=1, shard_dir=shards,
                                        tile_pairs=20_000)
    assert runner.invoke(app, ["visibility", str(SHOP), "--save", str(saved)]).exit_code == 0
    assert len(ShardedMatrix(shards).manifest["shards"]) > 4
    runs = 0
    for options in ([], ["--k", "2", "--coverage", "0.5"], ["--coverage", "0.8"]):
        common = ["--samples", "1000", *options]
        ours = _json(["optimize", str(SHOP), "--matrix", str(shards),
                      "--out", str(tmp_path / f"a{runs}"), *common])
        theirs = _json(["optimize", str(SHOP), "--matrix", str(saved), "--solver", "greedy",
                        "--out", str(tmp_path / f"b{runs}"), *common])
        runs += 1
        assert ours["sense"] == "min" and ours["problem"].endswith("out_of_core)")
        for key in ("chosen", "objective", "status", "k", "eta"):
            assert ours[key] == theirs[key], (options, key)
    # auto says on stderr that it ran greedy alone
    shown = runner.invoke(app, ["optimize", str(SHOP), "--matrix", str(shards),
                                "--out", str(tmp_path / "shown"), "--samples", "1000"])
    assert shown.exit_code == 0 and "auto ran greedy alone" in shown.stderr
    # p above what any placement reaches: proven infeasible, the same one line either way
    lines = []
    for matrix in (shards, saved):
        failed = runner.invoke(app, ["optimize", str(SHOP), "--matrix", str(matrix),
                                     "--coverage", "0.99", "--out", str(tmp_path / "none")])
        assert failed.exit_code == 1, failed.output
        lines.append([line for line in failed.stderr.splitlines()
                      if line.startswith("camplan:") and "warning" not in line])
    assert lines[0] == lines[1] and len(lines[0]) == 1 and "proven" in lines[0][0]
    assert ": coverage: " in lines[0][0] and "p = 0.99 of the sample weight" in lines[0][0]
    assert not (tmp_path / "none").exists()
