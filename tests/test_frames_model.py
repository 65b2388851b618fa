"""camplan.frames.model: cameras, requests, request files and their one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from camplan.errors import StudyError
from camplan.frames.model import Camera, Frame, Requests


def test_frame_rect_and_camera_clip_contains():
    assert Frame(1, 2, 0.5).rect() == (0.0, 1.25, 2.0, 2.75)
    camera = Camera(pan=(-5, 5), tilt=(-3, 3), zoom_levels=(2, 1, 4))
    assert camera.zoom_levels == (1.0, 2.0, 4.0) and camera.discrete
    assert camera.clip((9, -9, 2.9)) == Frame(5.0, -3.0, 2.0)
    assert camera.contains((5, -3, 4)) and not camera.contains((5, -3, 3))
    assert not camera.contains((5.1, 0, 1))
    assert camera.view() == (-13.0, -9.0, 13.0, 9.0)
    continuous = Camera(pan=(0, 0), tilt=(0, 0), zoom=(1, 2))
    assert continuous.clip((1, 1, 3)) == Frame(0, 0, 2) and not continuous.discrete


def test_requests_from_frames_and_rects():
    r = Requests.from_frames([[0, 0, 1], [2, 1, 0.5]], u=[1, 3])
    np.testing.assert_allclose(r.x1 - r.x0, [4, 2])
    np.testing.assert_allclose(r.area, [12, 3])
    assert len(r) == 2 and r.u[1] == 3
    rects = Requests.from_rects([[0, 0, 8, 3], [0, 0, 1, 6]])
    np.testing.assert_allclose(rects.z, [2, 2])  # max(w/4, h/3)
    with pytest.raises(ValueError):
        r.x0[0] = 5  # read-only arrays


@pytest.mark.parametrize(("build", "message"), [
    (lambda: Requests.from_rects([[0, 0, 0, 1]]), "requests[0].x1: must be > x0"),
    (lambda: Requests.from_rects([[0, 0, 1, 1], [0, 2, 1, 1]]), "requests[1].y1: must be > y0"),
    (lambda: Requests.from_rects([[0, 0, 1, 1]], z=[-1]), "requests[0].z: must be > 0"),
    (lambda: Requests.from_rects([[0, 0, 1, 1]], u=[-1]), "requests[0].u: must be >= 0"),
    (lambda: Requests.from_rects([[0, 0, np.inf, 1]]), "requests[0].x1: must be finite"),
    (lambda: Requests.from_rects(np.zeros((0, 4))), "requests: must hold at least one"),
    (lambda: Camera(pan=(1, 0), tilt=(0, 1), zoom=(1, 2)), "camera.pan: needs low <= high"),
    (lambda: Camera(pan=(0, 1), tilt=(0, 1)), "camera.zoom: give exactly one"),
    (lambda: Camera(pan=(0, 1), tilt=(0, 1), zoom=(0, 2)), "camera.zoom: must be > 0"),
    (lambda: Camera(pan=(0, 1), tilt=(0, 1), zoom_levels=(1, -2)), "camera.zoom_levels[1]"),
])
def test_invalid_input_names_the_field(build, message):
    with pytest.raises(StudyError) as error:
        build()
    assert str(error.value).startswith(message)
    assert "\n" not in str(error.value)


def test_load_yaml_and_json(tmp_path):
    text = """camera: {pan: [-10, 10], tilt: [-5, 5], zoom_levels: [1, 2]}
requests:
  - {x: 0, y: 1, z: 2, id: ann}
  - {x0: -5, y0: -2, x1: 3, y1: 4, z: 1.5, u: 2}
  - {x0: 1, y0: 1, x1: 9, y1: 4}
"""
    path = tmp_path / "r.yaml"
    path.write_text(text)
    requests, camera = Requests.load(path)
    assert camera.zoom_levels == (1.0, 2.0) and len(requests) == 3
    np.testing.assert_allclose(requests.x0, [-4, -5, 1])
    np.testing.assert_allclose(requests.z, [2, 1.5, 2])
    np.testing.assert_allclose(requests.u, [1, 2, 1])
    document = {"camera": {"pan": [0, 1], "tilt": [0, 1], "zoom": [1, 2]},
                "requests": [{"x": 0, "y": 0, "z": 1}]}
    (tmp_path / "r.json").write_text(json.dumps(document))
    assert len(Requests.load(tmp_path / "r.json")[0]) == 1


@pytest.mark.parametrize(("text", "message"), [
    ("camera: {pan: [0, 1], tilt: [0, 1], zoom: [1, 2]}\nrequests: []\n",
     "requests: must be a non-empty list"),
    ("camera: {pan: [0, 1], tilt: [0, 1], zoom: [1, 2]}\nrequests: [{x: 0, y: 0, z: -1}]\n",
     "requests[0].z: must be > 0"),
    ("camera: {pan: [0, 1], tilt: [0, 1], zoom: [1, 2]}\nrequests: [{x: 90, y: 0, z: 1}]\n",
     "requests[0]: lies outside the camera's field of view"),
    ("camera: {pan: [0, 1], tilt: [0, 1], zoom: [1, 2]}\nrequests: [{x: 0, y: 0}]\n",
     "requests[0].z: is required"),
    ("camera: {pan: [0, 1], tilt: [0, 1], zoom: [1, 2], roll: 3}\nrequests: [{x: 0, y: 0}]\n",
     "camera.roll: unknown field"),
    ("camera: {pan: [0, 1], tilt: [0, 1], zoom: [1, 2]}\nrequests: [{x: a, y: 0, z: 1}]\n",
     "requests[0].x: must be a number"),
    ("camera: [1\n", "not valid YAML"),
])
def test_bad_files_give_one_line_errors_with_the_path(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(StudyError) as error:
        Requests.load(path)
    assert str(error.value).startswith(f"{path}: {message}")
    assert "\n" not in str(error.value)
