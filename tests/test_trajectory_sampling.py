"""Trajectory sampling of the target plane (the dissertation's Fig. 3.4d)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import camplan
from camplan import StudyError
from camplan.targets import SamplingSpec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def room10():
    return camplan.load_study(ROOT / "environments" / "room10.yaml")


def _with_sampling(room10, **sampling):
    targets = room10.spec.targets.model_copy(update={"sampling": SamplingSpec(**sampling)})
    return camplan.Study.from_spec(room10.spec.model_copy(update={"targets": targets}),
                                   ROOT / "environments")


def test_points_every_spacing_along_each_path_outside_obstacles(room10):
    # a straight walkway through the pillar (x 6–7.5, y 3–5) and an L-shaped one
    study = _with_sampling(room10, method="trajectory", spacing=1.0,
                           paths=[[[0.5, 4.0], [9.5, 4.0]], [[1.0, 9.0], [1.0, 7.0], [3.0, 7.0]]])
    positions = study.targets.positions[:, :2]
    straight = np.column_stack([np.arange(1.0, 9.5, 1.0), np.full(9, 4.0)])
    kept = straight[(straight[:, 0] < 6) | (straight[:, 0] > 7.5)]  # x = 6 and 7 are pillar
    bent = np.array([[1.0, 8.5], [1.0, 7.5], [1.5, 7.0], [2.5, 7.0]])
    assert np.allclose(positions, np.concatenate([kept, bent]))
    assert len(study.targets) == len(positions) * room10.spec.targets.orientations
    assert np.allclose(study.targets.position[:, 2], room10.spec.targets.height)


def test_paths_outside_the_room_give_a_one_line_error(room10):
    with pytest.raises(StudyError, match=r"targets\.sampling\.paths"):
        _with_sampling(room10, method="trajectory", spacing=0.5,
                       paths=[[[20.0, 20.0], [30.0, 20.0]]])


@pytest.mark.parametrize(("sampling", "message"), [
    ({"method": "trajectory", "spacing": 1.0}, "needs paths"),
    ({"method": "trajectory", "spacing": 1.0, "paths": [[[0, 0]]]}, "at least 2 points"),
    ({"method": "trajectory", "paths": [[[0, 0], [1, 1]]]}, "needs spacing"),
    ({"method": "grid", "spacing": 1.0, "paths": [[[0, 0], [1, 1]]]}, "trajectory sampling only"),
])
def test_bad_trajectory_sampling_is_refused(sampling, message):
    with pytest.raises(ValueError, match=message):
        SamplingSpec(**sampling)


def test_a_study_file_with_trajectories_loads(tmp_path):
    text = (ROOT / "environments" / "room10.yaml").read_text().replace(
        "sampling: {method: grid, spacing: 1.0}",
        "sampling: {method: trajectory, spacing: 0.5, paths: [[[0.5, 1], [9.5, 1]]]}")
    path = tmp_path / "walkway.yaml"
    path.write_text(text)
    study = camplan.load_study(path)
    assert study.targets.n_positions == 18
    matrix = study.visibility(progress=False)
    assert matrix.shape == (18 * 8, len(study.candidates))
