"""The camplan CLI end to end: CliRunner in-process and a real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import trimesh
import yaml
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


# ---------------------------------------------------------------------------------- optimize
@pytest.fixture(scope="module")
def optimized(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("optimize")
    result = runner.invoke(app, ["optimize", str(SQUARE), "--solver", "greedy", "--samples",
                                 "5000", "--out", str(out), "--json", "--bound", "lp"])
    assert result.exit_code == 0, result.output
    (out / "stdout.json").write_text(result.stdout)
    return out


def test_optimize_writes_placement_map_and_summary(optimized: Path) -> None:
    names = sorted(p.name for p in optimized.iterdir())
    assert names == ["map.png", "placement.yaml", "stdout.json", "summary.json", "summary.md"]
    summary = json.loads((optimized / "summary.json").read_text())
    assert summary == json.loads((optimized / "stdout.json").read_text())
    assert summary["solver"] == "greedy" and summary["cameras"] == 8
    assert summary["bound"] >= summary["objective"]  # the LP bound of a FIX problem
    assert summary["bound_by"] in ("lp", "greedy")  # who proved it
    low, high = summary["eta_ci"]
    assert 0 < low <= summary["eta"] <= high < 1
    placement = yaml.safe_load((optimized / "placement.yaml").read_text())
    assert [c["candidate"] for c in placement["cameras"]] == summary["chosen"]
    study = load_study(SQUARE)
    first = placement["cameras"][0]
    assert first["position"] == pytest.approx(study.candidates.position[first["candidate"]])
    assert (optimized / "map.png").read_bytes()[:4] == b"\x89PNG"


def test_optimize_with_bip_min_and_cameras(tmp_path: Path) -> None:
    result = runner.invoke(app, ["optimize", str(SQUARE), "--coverage", "0.8", "--k", "1",
                                 "--solver", "bip", "--time-limit", "10", "--samples", "2000",
                                 "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["sense"] == "min" and summary["k"] == 1
    assert summary["status"] in ("optimal", "time_limit")
    result = runner.invoke(app, ["optimize", str(SQUARE), "--cameras", "3", "--solver",
                                 "annealing", "--time-limit", "0.5", "--samples", "2000",
                                 "--out", str(tmp_path / "fix"), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["cameras"] <= 3


def test_a_bound_that_gives_nothing_is_a_warning(tmp_path: Path) -> None:
    # room10's lifted SDP for k = 2 needs ~9 GB, over its memory limit: refused before it is
    # built; the result keeps the best other bound and says so
    result = runner.invoke(app, ["optimize", str(ROOT / "environments" / "room10.yaml"),
                                 "--solver", "greedy", "--k", "2", "--cameras", "8",
                                 "--bound", "sdp", "--samples", "500",
                                 "--out", str(tmp_path / "out"), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    shown = [line for line in result.stderr.splitlines() if "--bound: sdp:" in line]
    assert len(shown) == 1 and shown[0].startswith("camplan: warning: --bound: sdp: ")
    assert "memory" in shown[0] and shown[0].endswith("'s")
    assert [line for line in summary["warnings"] if line.startswith("--bound: sdp: ")]
    assert summary["bound_by"] in ("lp", "greedy") and summary["bound"] >= summary["objective"]


def test_optimize_infeasible_min_exits_1(tmp_path: Path) -> None:
    result = runner.invoke(app, ["optimize", str(ROOT / "environments" / "lab.yaml"),
                                 "--coverage", "1.0", "--out", str(tmp_path / "out")])
    assert result.exit_code == 1
    errors = [line for line in result.stderr.splitlines()
              if line.startswith("camplan: ") and not line.startswith("camplan: warning: ")]
    assert len(errors) == 1 and "--drop-unreachable" in errors[0]
    assert "()" not in errors[0]  # no Python method named to a CLI user
    assert not (tmp_path / "out").exists()


def test_evaluate_and_render_a_placement(optimized: Path, tmp_path: Path) -> None:
    placement = optimized / "placement.yaml"
    result = runner.invoke(app, ["evaluate", str(SQUARE), str(placement), "--samples", "5000",
                                 "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    evaluation = json.loads(result.stdout)
    assert len(evaluation["cameras"]) == 8
    assert all(0 < camera["sees"] < 1 for camera in evaluation["cameras"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["evaluation.json", "map.png"]
    scene_path = tmp_path / "scene.glb"
    result = runner.invoke(app, ["render", str(SQUARE), str(placement), "--out",
                                 str(scene_path)])
    assert result.exit_code == 0, result.output
    scene = trimesh.load(scene_path)
    assert isinstance(scene, trimesh.Scene)
    frusta = [name for name in scene.geometry if name.endswith("frustum")]
    assert len(frusta) == 8 and "walls" in scene.geometry


def test_evaluate_a_hand_made_camera(tmp_path: Path) -> None:
    placement = tmp_path / "hand.yaml"
    placement.write_text(yaml.safe_dump({"cameras": [
        {"type": "standard", "position": [0.1, 3.5, 1.5], "yaw_deg": 0, "pitch_deg": 0},
        {"type": "standard", "position": [6.9, 3.5, 1.5], "yaw_deg": 180}]}))
    result = runner.invoke(app, ["evaluate", str(SQUARE), str(placement), "--samples", "4000",
                                 "--k", "1", "--json"])
    assert result.exit_code == 0, result.output
    evaluation = json.loads(result.stdout)
    assert [c["candidate"] for c in evaluation["cameras"]] == [-1, -1]
    assert evaluation["eta"] > 0.2


def test_compare_writes_html_and_markdown(tmp_path: Path) -> None:
    result = runner.invoke(app, ["compare", str(SQUARE), "--solvers", "bip,greedy,swap",
                                 "--repeats", "2", "--time-limit", "5", "--samples", "2000",
                                 "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert [row["solver"] for row in report["rows"]] == ["bip", "greedy", "swap"]
    assert [row["runs"] for row in report["rows"]] == [1, 1, 2]  # greedy is not randomized: one run
    page = (tmp_path / "report.html").read_text()
    assert page.count("<tr>") == 1 + 3  # header and one row per solver
    assert page.count("data:image/png;base64,") == 3
    markdown = (tmp_path / "report.md").read_text()
    assert "| bip |" in markdown and "![convergence](convergence.png)" in markdown
    for name in ("convergence.png", "bars.png", "placements.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_solvers_lists_availability() -> None:
    result = runner.invoke(app, ["solvers", "--json"])
    assert result.exit_code == 0
    rows = {row["solver"]: row for row in json.loads(result.stdout)["solvers"]}
    assert rows["bip"]["available"] and rows["bip"]["exact"]
    assert {"greedy", "lp", "annealing"} <= set(rows)


@pytest.mark.parametrize(("arguments", "expected"), [
    (["optimize", "{study}", "--solver", "gurobi"], "unknown solver 'gurobi'"),
    (["optimize", "{study}", "--bound", "qp"], "--bound"),
    (["optimize", "{missing}"], "study file not found"),
    (["optimize", "{bad_yaml}"], "invalid YAML"),
    (["compare", "{study}", "--solvers", "greedy,nope"], "unknown solver 'nope'"),
    (["evaluate", "{study}", "{unknown_candidate}"], "cameras[0].candidate: unknown candidate"),
    (["evaluate", "{study}", "{missing}"], "placement file not found"),
    (["render", "{study}", "{unknown_candidate}", "--out", "{out}/s.glb"], "unknown candidate"),
    (["render", "{study}", "{unknown_candidate}", "--out", "{out}/s.obj"], "expected a .glb"),
])
def test_bad_inputs_exit_2_with_one_line_and_no_output(tmp_path: Path, arguments, expected):
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("targets: [oops\n")
    unknown = tmp_path / "placement.yaml"
    unknown.write_text(yaml.safe_dump({"cameras": [{"candidate": 9999}]}))
    out = tmp_path / "out"
    values = {"study": str(SQUARE), "missing": str(tmp_path / "nope.yaml"),
              "bad_yaml": str(bad_yaml), "unknown_candidate": str(unknown), "out": str(out)}
    command = [a.format(**values) for a in arguments]
    if command[0] in ("optimize", "compare"):
        command += ["--out", str(out)]
    result = runner.invoke(app, command)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert not out.exists()
