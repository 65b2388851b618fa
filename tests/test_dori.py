"""DORI zones (issue 17, item 2): levels, the k-th best density, fractions of the floor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from camplan import Environment, load_study
from camplan.cameras import CameraType, CandidateTable
from camplan.report.dori import EDITIONS, DoriScale, dori_map, kth_largest, required_density
from camplan.report.plots import REASONS, occlusion_reasons
from camplan.targets import DORI_DENSITY, TargetSamples

ROOT = Path(__file__).resolve().parents[1]
CAMERA = CameraType("c", 1920, 1080, 1000.0, 1000.0)


def _targets(height: float = 1.5) -> TargetSamples:
    return TargetSamples.product([[1.0, 1.0, height]], np.radians(np.arange(0, 360, 45)), None,
                                 0.1)


def test_scales_name_the_editions() -> None:
    scale = DoriScale.of("2015")
    assert dict(zip(scale.names, scale.densities, strict=True)) == DORI_DENSITY
    assert scale.title == "IEC 62676-4:2015"
    assert list(DoriScale.of("2025").densities) == [20, 40, 80, 125, 250, 500, 1500]
    assert scale.level_of([0, 24.9, 25, 62.5, 124, 250, 1e4]).tolist() == [0, 0, 1, 2, 2, 4, 4]
    assert len(scale.labels) == len(scale.colours) == 5
    with pytest.raises(ValueError, match="edition"):
        DoriScale.of("2014")
    assert set(EDITIONS) == {"2015", "2025"}


def test_kth_largest() -> None:
    values = np.array([[3.0, 1.0, 2.0], [0.0, 5.0, 0.0]])
    assert kth_largest(values, 1).tolist() == [3, 5]
    assert kth_largest(values, 2).tolist() == [2, 0]
    assert kth_largest(values, 4).tolist() == [0, 0]


def test_one_camera_in_a_box_matches_f_over_d() -> None:
    """A camera at target height looking along +x: a frontal target d metres ahead has
    ρ = f / d px/m, so the levels fall at d = f / 250, f / 125, f / 62.5, f / 25."""
    room = Environment.box(60.0, 4.0, 3.0)
    camera = CandidateTable([[0.05, 2.0, 1.5]], [0.0], [0.0], [0], [0], [CAMERA])
    result = dori_map(room, camera, _targets(), k=1, cell=0.5)
    on_axis = np.abs(result.grid.xy[:, 1] - 2.25) < 1e-9
    d = result.grid.xy[on_axis, 0] - 0.05  # depth along the axis
    # facing the camera (θ = 180°) the target's edge is at one depth d: ‖l'‖ = f · 2w / d
    far = d > 1
    assert result.density[on_axis][far] == pytest.approx(1000.0 / d[far], rel=1e-4)
    level = result.level[on_axis]
    assert level[far & (d < 4)].min() == 4 and level[(d > 16.5) & (d < 39.5)].max() == 1
    assert level[d > 40.5].max() == 0
    assert result.fractions.sum() == pytest.approx(1.0)
    assert result.fraction_at_least("detect") == pytest.approx(np.mean(result.level >= 1))
    newer = dori_map(room, camera, _targets(), k=1, cell=0.5, edition="2025")
    assert len(newer.fractions) == 8
    assert newer.level[on_axis][far & (d < 1.9)].min() == 6  # validate ≥ 500 px/m: d ≤ 2 m
    assert newer.level[on_axis][d > 50.5].max() == 0  # overview needs 20 px/m: d ≤ 50 m
    # the same camera counted twice does not exist: with k = 2 nothing reaches any level
    assert dori_map(room, camera, _targets(), k=2, cell=0.5).level.max() == 0


def test_required_density_of_the_bundled_studies() -> None:
    assert required_density(load_study(ROOT / "environments" / "office_mesh.yaml")) == 62.5
    assert required_density(load_study(ROOT / "environments" / "room10.yaml")) == 25.0


def test_cells_behind_the_pillar_are_missed_because_of_the_obstacle() -> None:
    """room10's pillar spans x 6–7.5, y 3–5; one camera on the west wall looking east: the
    cells right behind the pillar are missed for the obstacle, those beside the camera for
    being out of view."""
    study = load_study(ROOT / "environments" / "room10.yaml")
    camera = CandidateTable([[0.05, 4.0, 1.5]], [0.0], [0.0], [0], [0], study.camera_types)
    result = dori_map(study.environment, camera, study.targets, k=1, cell=0.25)
    reasons = occlusion_reasons(study.environment, camera, result, 25.0)
    xy = result.grid.xy
    behind = (xy[:, 0] > 8) & (np.abs(xy[:, 1] - 4) < 0.6)
    assert np.all(reasons.reason[behind] == REASONS.index("obstacle"))
    assert np.all(reasons.missed[behind] == 1)
    assert reasons.obstacles == ["pillar"]  # named as in the study file
    beside = (xy[:, 0] < 0.3) & (np.abs(xy[:, 1] - 8) < 1)
    assert np.all(reasons.reason[beside] == REASONS.index("out of view"))
    front = (np.abs(xy[:, 0] - 3) < 0.3) & (np.abs(xy[:, 1] - 4) < 0.3)
    # in front of the camera, only the orientations facing away are missed: "angle"
    assert np.all(reasons.reason[front] == REASONS.index("angle"))
    assert np.all((reasons.missed[front] > 0) & (reasons.missed[front] < 1))
