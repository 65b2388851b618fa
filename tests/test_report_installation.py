"""`camplan report` (issue 17, item 4): the installation report as HTML and as a PDF printed
by headless Chromium, its bill of materials and its bandwidth/storage model."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pypdf
import pytest
import yaml
from typer.testing import CliRunner

from camplan.cameras import CameraType, CandidateTable
from camplan.cli import app
from camplan.report.bitrate import BITS_PER_PIXEL, stream_budget
from camplan.report.installation import find_chromium
from camplan.report.spec import ReportSpec

ROOT = Path(__file__).resolve().parents[1]
ROOM10 = ROOT / "environments" / "room10.yaml"
CANDIDATES = [3, 130, 290]
runner = CliRunner()


def _placement(tmp_path: Path) -> Path:
    path = tmp_path / "placement.yaml"
    path.write_text(yaml.safe_dump({"study": "room10", "solver": "hand",
                                    "cameras": [{"candidate": c} for c in CANDIDATES]}))
    return path


def _chromium_or_skip() -> None:
    if find_chromium() is None:
        if os.environ.get("CI") == "true":
            pytest.fail("CI must have chromium (see .ci/run)")
        pytest.skip("headless Chromium not installed")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One `camplan report` run (with --pdf when Chromium is here) shared by the tests."""
    tmp_path = tmp_path_factory.mktemp("report")
    html, pdf, exports = tmp_path / "r.html", tmp_path / "r.pdf", tmp_path / "exports"
    arguments = ["report", str(ROOM10), str(_placement(tmp_path)), "--out", str(html),
                 "--exports", str(exports), "--views", str(tmp_path / "views"),
                 "--samples", "3000", "--json"]
    if find_chromium() is not None:
        arguments += ["--pdf", str(pdf)]
    result = runner.invoke(app, arguments)
    assert result.exit_code == 0, result.output
    return html, pdf, exports, json.loads(result.stdout)


def test_report_html_sections_and_exports(report) -> None:
    html, _, exports, summary = report
    assert summary["cameras"] == len(CANDIDATES) and 0 < summary["eta"] < 1
    assert sum(summary["dori_fractions"].values()) == pytest.approx(1.0)
    assert str(html) in summary["files"]
    page = html.read_text()
    for title in ("Installation report — room10", "DORI zones (IEC 62676-4:2015)",
                  "Bill of materials", "Bandwidth and storage"):
        assert title in page
    assert len(re.findall(r'<section class="camera">', page)) == len(CANDIDATES)
    shares = re.findall(r"floor at ≥ 25 px/m by it</th><td>([\d.]+)%", page)
    assert len(shares) == len(CANDIDATES) and all(0 < float(s) < 100 for s in shares)
    assert len(re.findall(r'src="data:image/png;base64,', page)) == 2 + len(CANDIDATES)
    assert sorted(p.name for p in exports.iterdir()) == [
        "cameras.csv", "cameras.dxf", "cameras.geojson", "scene.glb"]
    views = sorted(p.name for p in (html.parent / "views").iterdir())
    assert views == [f"camera_{i + 1}.png" for i in range(len(CANDIDATES))]


def test_report_pdf_printed_by_chromium(report) -> None:
    _chromium_or_skip()
    reader = pypdf.PdfReader(report[1])
    assert len(reader.pages) >= 4  # cover, DORI, cameras, lists: each starts a page
    text = "\n".join(p.extract_text() for p in reader.pages)
    assert "Bill of materials" in text and f"Camera {len(CANDIDATES)}" in text
    images = [image for p in reader.pages for image in p.images]
    assert len(images) == 2 + len(CANDIDATES)  # the two maps and one view per camera
    assert all(image.image.width >= 300 for image in images)


def test_bill_of_materials_and_stream_totals(report) -> None:
    page = report[0].read_text()
    # three fire-i cameras at cost 1; 1650 × 1238 px × 15 fps × 0.08 bit = 2.45 Mbit/s each
    assert "<td>fire-i</td><td>8 mm, 60.0° × 46.9°</td><td>3</td><td>1</td><td>3</td>" in page
    each = 1650 * 1238 * 15 * 0.08 / 1e6
    assert f"<td>total</td><td></td><td></td><td>{3 * each:.2f}</td>" in page


def test_stream_budget_formula() -> None:
    kind = CameraType("hd", 1920, 1080, 1000.0, 1000.0)
    cameras = CandidateTable(np.zeros((2, 3)), [0, 0], [0, 0], [0, 0], [0, 1], [kind])
    budget = stream_budget(cameras, ReportSpec(fps=30, retention_days=10))
    assert budget.mbit_s == pytest.approx([1920 * 1080 * 30 * 0.08 / 1e6] * 2)
    assert budget.total_mbit_s == pytest.approx(9.953, abs=1e-3)  # ≈ 5 Mbit/s per 1080p30
    assert budget.storage_tb[0] == pytest.approx(4.977e6 / 8 * 86_400 * 10 / 1e12, rel=1e-3)
    motion = stream_budget(cameras, ReportSpec(fps=30, retention_days=10, recording="motion",
                                               motion_fraction=0.25, codec="h265"))
    ratio = BITS_PER_PIXEL["h265"] / BITS_PER_PIXEL["h264"] * 0.25
    assert motion.total_storage_tb == pytest.approx(budget.total_storage_tb * ratio)


def test_a_placement_of_another_study_is_warned_about(tmp_path: Path) -> None:
    placement = tmp_path / "p.yaml"
    placement.write_text(yaml.safe_dump({"study": "lab", "cameras": [{"candidate": 3}]}))
    result = runner.invoke(app, ["report", str(ROOM10), str(placement), "--out",
                                 str(tmp_path / "r.html"), "--samples", "500"])
    assert result.exit_code == 0, result.output
    assert "camplan: warning: " in result.stderr and "'lab'" in result.stderr


def test_bad_options_exit_2_and_write_nothing(tmp_path: Path) -> None:
    placement = _placement(tmp_path)
    result = runner.invoke(app, ["report", str(ROOM10), str(placement), "--out",
                                 str(tmp_path / "r.txt")])
    assert result.exit_code == 2 and result.stderr.startswith("camplan: --out: ")
    document = yaml.safe_load(ROOM10.read_text())
    document["report"] = {"codec": "divx"}
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(document))
    result = runner.invoke(app, ["report", str(study), str(placement), "--out",
                                 str(tmp_path / "r.html")])
    assert result.exit_code == 2
    assert result.stderr.startswith(f"camplan: {study}: report.codec: ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["placement.yaml", "study.yaml"]
