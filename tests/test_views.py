"""Each camera's rendered view agrees with the visibility matrix (issue 17, item 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from camplan import load_study, visibility_matrix
from camplan.cameras import CandidateTable
from camplan.cli import app
from camplan.report.views import (
    FLOOR,
    OBSTACLE,
    WALL,
    RayCaster,
    person_marker,
    project_to_frame,
    range_at,
    render_view,
)
from camplan.visibility import make_backend
from camplan.visibility.conditions import CameraArrays, position_stage_block

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ["room10.yaml", "office_mesh.yaml"]


def _pixels(points, cameras, index, view):
    u, v, depth = project_to_frame(points, cameras, index, view.frame)
    inside = (depth > 0) & (u >= 0) & (u < view.frame.width) & (v >= 0) & (
        v < view.frame.height)
    row = np.clip(np.floor(v).astype(int), 0, view.frame.height - 1)
    col = np.clip(np.floor(u).astype(int), 0, view.frame.width - 1)
    return inside, view.distance[row, col]


@pytest.mark.parametrize("name", STUDIES)
def test_every_seen_sample_is_in_the_image_and_unhidden(name: str) -> None:
    study = load_study(ROOT / "environments" / name)
    rows = np.linspace(0, len(study.candidates) - 1, 12).astype(int)
    cameras = study.candidates.subset(rows)
    matrix = visibility_matrix(study.environment, cameras, study.targets,
                               progress=False).matrix.tocsc()
    caster = RayCaster(study.environment)
    occlusion = make_backend("embree", study.environment.mesh)
    centres = study.targets.positions
    checked = hidden_checked = 0
    for index in range(len(cameras)):
        view = render_view(caster, cameras, index, 320)
        assert view.distance.shape == (view.frame.height, 320)
        seen = study.targets.position[matrix[:, [index]].indices]
        distance = np.linalg.norm(seen - cameras.position[index], axis=1)
        inside, depth = _pixels(seen, cameras, index, view)
        assert inside.all()
        assert np.all(depth >= distance - 1e-3), f"camera {index}: a seen sample is hidden"
        checked += len(seen)
        # and the converse: centres in the field of view whose line of sight is blocked are
        # hidden in the depth image
        framed = centres[position_stage_block(CameraArrays.of(cameras), np.array([index]),
                                              centres)[0]]
        blocked = framed[occlusion.blocked(np.repeat(cameras.position[[index]], len(framed),
                                                     axis=0), framed)]
        inside, depth = _pixels(blocked, cameras, index, view)
        assert np.all(depth < np.linalg.norm(blocked - cameras.position[index], axis=1))
        hidden_checked += len(blocked)
    assert checked > 500 and hidden_checked > 5


def test_view_sees_the_pillar_walls_and_floor() -> None:
    study = load_study(ROOT / "environments" / "room10.yaml")
    caster = RayCaster(study.environment)
    # a camera on the west wall at y = 4, looking east at the pillar (6–7.5 × 3–5)
    one = CandidateTable([[0.05, 4.0, 1.5]], [0.0], [0.0], [0], [0], study.camera_types)
    view = render_view(caster, one, 0, 160)
    kinds = set(np.unique(view.kind).tolist())
    assert {WALL, OBSTACLE, FLOOR} <= kinds
    centre = view.distance[view.frame.height // 2, view.frame.width // 2]
    assert centre == pytest.approx(5.95, abs=0.01)  # the pillar's west face at x = 6
    assert view.kind[view.frame.height // 2, view.frame.width // 2] == OBSTACLE
    assert view.kind[view.frame.height // 2, 2] == WALL  # the left edge looks at the wall


def test_person_marker_sits_at_the_dori_range() -> None:
    study = load_study(ROOT / "environments" / "office_mesh.yaml")
    cameras = study.candidates.subset(np.array([0]))
    distance = range_at(cameras, 0, 62.5)
    assert distance == pytest.approx(min(cameras.fx[0], cameras.fy[0]) / 62.5)
    corners = person_marker(cameras, 0, distance, 1.6)
    face = np.array([corners[:2, 0].mean(), corners[:2, 1].mean(), 1.6])
    assert np.linalg.norm(face - cameras.position[0]) == pytest.approx(distance)
    assert corners[:, 2].tolist() == [0.0, 0.0, 1.8, 1.8]


def test_render_views_option_writes_one_png_per_camera(tmp_path: Path) -> None:
    study_path = ROOT / "environments" / "room10.yaml"
    placement = tmp_path / "placement.yaml"
    placement.write_text(yaml.safe_dump({"cameras": [{"candidate": 3}, {"candidate": 100}]}))
    result = CliRunner().invoke(app, ["render", str(study_path), str(placement), "--out",
                                      str(tmp_path / "s.glb"), "--views",
                                      str(tmp_path / "views")])
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in (tmp_path / "views").iterdir())
    assert names == ["camera_1.png", "camera_2.png"]
    assert (tmp_path / "views" / "camera_1.png").read_bytes()[:4] == b"\x89PNG"
