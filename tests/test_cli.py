"""The camplan CLI end to end: CliRunner in-process and a real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from camplan import VisibilityMatrix, load_study
from camplan.cli import app

ROOT = Path(__file__).resolve().parents[1]
SQUARE = ROOT / "environments" / "square.yaml"
runner = CliRunner()


def test_visibility_json_matches_the_library(tmp_path: Path) -> None:
    save, plot = tmp_path / "m.npz", tmp_path / "map.png"
    result = runner.invoke(app, ["visibility", str(SQUARE), "--json", "--save", str(save),
                                 "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    vm = load_study(SQUARE).visibility()
    assert summary["targets"] == vm.shape[0] == 392
    assert summary["candidates"] == vm.shape[1] == 224
    assert summary["nonzeros"] == vm.matrix.nnz
    assert summary["pruned_before_casting"] == summary["pairs"] - summary["survived_cheap_tests"]
    assert summary["unseen_targets"] == vm.unseen(1).size
    assert (VisibilityMatrix.load(save).matrix != vm.matrix).nnz == 0
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz", "map.png"]


def test_visibility_table_output() -> None:
    result = runner.invoke(app, ["visibility", str(SQUARE), "--backend", "fcl"])
    assert result.exit_code == 0, result.output
    assert "392 × 224" in result.stdout
    assert "fcl" in result.stdout


def test_run_writes_the_four_results(tmp_path: Path) -> None:
    out = tmp_path / "square"
    result = runner.invoke(app, ["run", str(SQUARE), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == [
        "coverage.png", "summary.json", "summary.md", "visibility.npz"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["study"] == "square" and summary["k"] == 2
    assert "coverage.png" in (out / "summary.md").read_text()


BAD_CASES = {
    "missing file": (None, "study file not found"),
    "invalid yaml": ("environment: [unclosed\n", "invalid YAML"),
    "wrong type": ("environment:\n  boundary: 5\n", "environment.boundary"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_study_exits_2_with_one_line(tmp_path: Path, case: str) -> None:
    text, expected = BAD_CASES[case]
    study = tmp_path / "bad.yaml"
    if text is not None:
        study.write_text(text)
    save = tmp_path / "out" / "m.npz"
    result = runner.invoke(app, ["visibility", str(study), "--save", str(save)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert str(study) in lines[0] and expected in lines[0]
    assert not save.parent.exists()


def test_unknown_backend_and_wrong_suffix_exit_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["visibility", str(SQUARE), "--backend", "optix"])
    assert result.exit_code == 2 and "--backend" in result.stderr
    result = runner.invoke(app, ["visibility", str(SQUARE), "--save", str(tmp_path / "m.txt")])
    assert result.exit_code == 2 and "--save" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_real_subprocess(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "camplan.cli", "visibility", str(SQUARE), "--json"]
    done = subprocess.run(command, capture_output=True, text=True, check=False, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["candidates"] == 224
    done = subprocess.run([*command[:4], str(tmp_path / "none.yaml")], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "none.yaml" in done.stderr
