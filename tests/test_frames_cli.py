"""`camplan frames`: the result, the drawing, and one-line errors with exit 2 before compute."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from camplan.cli import app
from camplan.frames import Requests, select

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "environments" / "frames" / "requests.yaml"
runner = CliRunner()


def test_sample_file_json_and_plot(tmp_path: Path):
    plot = tmp_path / "frames.png"
    result = runner.invoke(app, ["frames", str(SAMPLE), "--json", "--epsilon", "0.2",
                                 "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    requests, camera = Requests.load(SAMPLE)
    expected = select(requests, camera, epsilon=0.2)
    assert summary["method"] == expected.method == "lattice"
    assert summary["frame"] == dict(expected.frame._asdict())
    assert [row["id"] for row in summary["satisfaction"]][:2] == ["ann", "bob"]
    assert np.allclose([row["s"] for row in summary["satisfaction"]], expected.satisfaction)
    assert summary["guarantee"] <= 0.2 + 1e-12
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_panorama_image_is_drawn(tmp_path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(tmp_path / "pano.png", np.random.default_rng(0).random((30, 80, 3)))
    data = yaml.safe_load(SAMPLE.read_text())
    data["panorama"] = "pano.png"
    path = tmp_path / "req.yaml"
    path.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["frames", str(path), "--method", "lattice-bnb",
                                 "--epsilon", "0.3", "--plot", str(tmp_path / "out.png")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out.png").stat().st_size > 1000


def edited(tmp_path: Path, change) -> Path:
    data = yaml.safe_load(SAMPLE.read_text())
    change(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


CASES = {
    "negative size": (lambda d: d["requests"][1].update(z=-2), [], "requests[1].z: must be > 0"),
    "outside the range": (lambda d: d["requests"][0].update(x=500), [],
                          "requests[0]: lies outside the camera's field of view"),
    "empty requests": (lambda d: d.update(requests=[]), [], "requests: must be a non-empty"),
    "unknown metric": (lambda d: None, ["--metric", "area"], "--metric: unknown metric"),
    "unknown method": (lambda d: None, ["--method", "magic"], "--method: unknown method"),
    "bad epsilon": (lambda d: None, ["--epsilon", "1.5"], "--epsilon: must be in [0, 1)"),
    "missing panorama": (lambda d: d.update(panorama="nope.png"), [], "panorama: no such image"),
    "lattice on discrete zoom": (
        lambda d: d["camera"].update(zoom=None, zoom_levels=[3, 6, 12]) or d["camera"].pop("zoom"),
        ["--method", "lattice"], "camera.zoom: the lattice needs a continuous zoom range"),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path: Path, case):
    change, options, message = CASES[case]
    path = edited(tmp_path, change)
    plot = tmp_path / "never.png"
    result = runner.invoke(app, ["frames", str(path), *options, "--plot", str(plot)])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("camplan: ") and message in lines[0]
    assert "Traceback" not in result.output and not plot.exists()


def test_real_subprocess_exit_code(tmp_path: Path):
    path = edited(tmp_path, lambda d: d["requests"][1].update(z=-2))
    done = subprocess.run([sys.executable, "-m", "camplan.cli", "frames", str(path)],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr.strip() == f"camplan: {path}: requests[1].z: must be > 0, got -2.0"
