"""The bundled camera catalogue (issue 17, item 6): types selectable by name in studies."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from camplan.cameras import CameraType, CameraTypeSpec
from camplan.cameras.catalogue import catalogue, focal_range
from camplan.cli import app
from camplan.study import load_study

ROOT = Path(__file__).resolve().parents[1]


def test_every_entry_is_a_valid_camera_type() -> None:
    entries = catalogue()
    assert len(entries) >= 5
    for name, entry in entries.items():
        low, high = focal_range(entry)
        for focal in {low, high}:
            kind = CameraType.from_spec(CameraTypeSpec.model_validate(
                {"catalogue": name, "focal_length_mm": focal}))
            assert (kind.width, kind.height) == tuple(entry["resolution"])
            # f in pixels = focal length / pixel pitch
            assert kind.fx == pytest.approx(focal * 1e3 / entry["pixel_pitch_um"])
        assert entry["cost"] > 0 and entry["description"] and entry["sensor"]


def test_a_wide_lens_is_about_90_degrees() -> None:
    spec = CameraTypeSpec.model_validate({"catalogue": "generic-2mp-fixed-2.8"})
    kind = CameraType.from_spec(spec)
    assert np.degrees(kind.hfov) == pytest.approx(89.7, abs=0.5)
    assert spec.name == "generic-2mp-fixed-2.8" and spec.cost == 1.0


def _study(tmp_path: Path, camera: dict) -> Path:
    document = yaml.safe_load((ROOT / "environments" / "room10.yaml").read_text())
    document["camera_types"] = [camera]
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def test_a_study_selects_a_catalogue_type_by_name(tmp_path: Path) -> None:
    path = _study(tmp_path, {"name": "fire-i", "catalogue": "generic-4mp-vari-2.8-12",
                             "focal_length_mm": 6, "cost": 2.5})
    study = load_study(path)
    kind = study.camera_types[0]
    assert (kind.width, kind.height, kind.cost) == (2560, 1440, 2.5)
    assert kind.fx == pytest.approx(3000.0)
    assert study.spec.camera_types[0].catalogue == "generic-4mp-vari-2.8-12"


@pytest.mark.parametrize(("camera", "message"), [
    ({"name": "a", "catalogue": "nikon-f"}, "camera_types[0].catalogue: unknown camera type"),
    ({"name": "a", "catalogue": "generic-4mp-vari-2.8-12", "focal_length_mm": 20},
     "camera_types[0].focal_length_mm: 20 mm is outside"),
    ({"name": "a", "catalogue": "generic-2mp-fixed-2.8", "hfov_deg": 40},
     "camera_types[0].hfov_deg: a catalogue type gives its own intrinsics"),
])
def test_bad_catalogue_use_is_one_line_exit_2(tmp_path: Path, camera: dict,
                                              message: str) -> None:
    path = _study(tmp_path, camera)
    result = CliRunner().invoke(app, ["visibility", str(path)])
    assert result.exit_code == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert result.stderr.startswith(f"camplan: {path}: {message}")
