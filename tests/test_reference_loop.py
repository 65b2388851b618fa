"""The vectorized matrix equals a plain per-pair loop written from DESIGN §1 alone.

The loop below re-derives every condition with scalar math (one camera, one target sample at a
time); only the environment-occlusion segment test of one pair reuses a backend (FCL's
``blocked`` on a single segment), since that is a mesh query, not part of the model.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import camplan
from camplan.study import Study, parse_study
from camplan.visibility import FclBackend, explain_pairs, visibility_matrix

ENVIRONMENTS = Path(__file__).resolve().parents[1] / "environments"

# A small lab: a shelf and a desk, a beam under the ceiling, mutual occlusion, two camera types
# with depth-of-field limits, wall cameras at target height and pitched ceiling cameras.
SMALL_LAB = """
name: small-lab
environment:
  boundary: [[0, 0], [5.2, 0], [5.2, 3.7], [0, 3.7]]
  wall_height: 2.5
  obstacles:
    - {name: shelf, polygon: [[0.0, 0.6], [0.45, 0.6], [0.45, 3.1], [0.0, 3.1]], height: 1.8}
    - {name: desk, polygon: [[2.0, 2.95], [4.4, 2.95], [4.4, 3.7], [2.0, 3.7]], height: 0.75}
    - {name: pillar, polygon: [[2.6, 1.2], [3.0, 1.2], [3.0, 1.6], [2.6, 1.6]], height: 2.5}
    - {name: beam, polygon: [[3.8, 0.0], [4.0, 0.0], [4.0, 3.7], [3.8, 3.7]], height: 0.3,
       base: 1.9}
camera_types:
  - name: near
    resolution: [640, 480]
    hfov_deg: 60
    vfov_deg: 45
    depth_of_field: [0.8, 4.0]
  - name: far
    resolution: [1280, 720]
    hfov_deg: 40
    depth_of_field: [1.5, 20]
    cost: 1.5
mounts:
  - kind: wall
    height: 1.5
    spacing: 1.1
    offset: 0.05
    yaw: 5
    yaw_span_deg: 150
    camera_types: [near]
  - kind: points
    points: [[1.3, 1.9, 2.4], [4.6, 1.1, 2.4]]
    yaw: 6
    pitch_deg: [-20, -45]
targets:
  height: 1.3
  sampling: {method: grid, spacing: 0.7}
  orientations: 6
  orientation_offset_deg: 7
  size: 0.2
  angle_of_view_deg: 150
  min_pixels: 20
  occlusion: {beta_deg: 40, beta_m_deg: 65}
"""


@pytest.fixture(scope="module")
def study():
    return Study.from_spec(parse_study(SMALL_LAB, "small-lab.yaml"))


def _reference(study, values=False):
    """Dense (targets × candidates) matrix from one scalar test per pair."""
    cand, tgt = study.candidates, study.targets
    fcl = FclBackend(study.environment.mesh)
    segment_cache: dict[tuple[int, int], bool] = {}
    w, view, t_min = tgt.half_width, tgt.angle_of_view, tgt.min_pixels
    beta_m = tgt.occluder_width
    out = np.zeros((len(tgt), len(cand)))
    for i in range(len(cand)):
        c = cand.position[i]
        cam = cand.camera_types[cand.type[i]]
        psi, phi = cand.yaw[i], cand.pitch[i]
        forward = np.array([math.cos(phi) * math.cos(psi), math.cos(phi) * math.sin(psi),
                            math.sin(phi)])
        right = np.array([math.sin(psi), -math.cos(psi), 0.0])
        up = np.cross(right, forward)

        def image(x, c=c, forward=forward, right=right, up=up, cam=cam):
            d = x - c
            depth = float(forward @ d)
            if depth <= 0:  # behind the camera (or in its plane): no image
                return math.nan, math.nan, depth
            return cam.fx * float(right @ d) / depth, cam.fy * float(up @ d) / depth, depth

        for j in range(len(tgt)):
            p, theta = tgt.position[j], tgt.theta[j]
            # 2. depth of field and field of view of the centre
            distance = float(np.linalg.norm(p - c))
            if not (distance > 0 and cam.d_min <= distance <= cam.d_max):
                continue
            u, v, depth = image(p)
            if not (depth > 0 and abs(u) <= cam.width / 2 and abs(v) <= cam.height / 2):
                continue
            # 3. angle of view: 3D angle between v_P and C − P
            to_camera = c - p
            v_p = np.array([math.cos(theta), math.sin(theta), 0.0])
            cos_alpha = float(v_p @ to_camera) / distance
            if math.acos(max(-1.0, min(1.0, cos_alpha))) > view / 2 + 1e-9:
                continue
            # 4. mutual occlusion: the sight line on Γ, from the start of the angle of view
            if beta_m > 0 and not math.isnan(tgt.beta_start[j]):
                sight = math.atan2(to_camera[1], to_camera[0])
                relative = (sight - (theta - view / 2)) % (2 * math.pi)
                if (relative - tgt.beta_start[j]) % (2 * math.pi) < beta_m:
                    continue
            # resolution: ‖l'‖ > T
            across = np.array([math.sin(theta), -math.cos(theta), 0.0]) * w
            u1, v1, d1 = image(p + across)
            u2, v2, d2 = image(p - across)
            if d1 <= 0 or d2 <= 0:
                continue
            length = math.hypot(u1 - u2, v1 - v2)
            if not length > t_min:
                continue
            # 1. environment occlusion of the segment C–P
            key = (i, int(tgt.position_index[j]))
            if key not in segment_cache:
                segment_cache[key] = bool(fcl.blocked(c[None], p[None])[0])
            if segment_cache[key]:
                continue
            out[j, i] = length / (2 * w) if values else 1.0
    return out


@pytest.fixture(scope="module")
def reference(study):
    return _reference(study, values=True)


def test_the_small_study_exercises_every_condition(study, reference):
    assert study.targets.mutual_occlusion
    assert len(np.unique(study.candidates.pitch)) == 3
    n_pairs = reference.size
    visible = int((reference > 0).sum())
    # a non-trivial matrix: neither empty nor full, and every candidate type contributes
    assert 0.02 * n_pairs < visible < 0.5 * n_pairs
    for t in range(len(study.camera_types)):
        assert (reference[:, study.candidates.type == t] > 0).any()


@pytest.mark.parametrize("backend", ["embree", "fcl"])
def test_vectorized_pattern_equals_the_reference_loop(study, reference, backend):
    result = visibility_matrix(study.environment, study.candidates, study.targets,
                               backend=backend, chunk_size=5, progress=False)
    got = result.matrix.toarray() != 0
    want = reference > 0
    mismatched = np.argwhere(got != want)
    assert mismatched.size == 0, f"{len(mismatched)} pairs differ, first (target, cand): " \
                                 f"{mismatched[:5].tolist()}"


def test_density_values_equal_the_reference_loop(study, reference):
    result = visibility_matrix(study.environment, study.candidates, study.targets,
                               backend="embree", values="density", progress=False)
    got = result.matrix.toarray()
    assert result.matrix.dtype == np.float32
    np.testing.assert_array_equal(got != 0, reference != 0)
    np.testing.assert_allclose(got, reference, rtol=1e-6)
    # density = length / 2w, so min_pixels 20 on a 0.2 m target means > 100 px/m
    assert got[got > 0].min() > 100.0


def test_each_condition_is_decisive_somewhere(study):
    """Every condition alone rejects some pairs that pass all the others, so the equality above
    is not carried by one dominant condition."""
    n, m = len(study.candidates), len(study.targets)
    cam, tgt = np.repeat(np.arange(n), m), np.tile(np.arange(m), n)
    r = explain_pairs(study.candidates, study.targets, cam, tgt)
    conditions = {"fov and depth of field": r.depth_of_field_and_fov,
                  "angle of view": r.angle_of_view, "mutual occlusion": r.mutual_occlusion,
                  "resolution": r.resolution}
    for label, ok in conditions.items():
        others = np.logical_and.reduce([v for k, v in conditions.items() if k != label])
        assert (others & ~ok).sum() > 50, label
    # depth of field alone (distance outside [d_min, d_max] with the centre in the image)
    c = study.candidates
    distance = np.linalg.norm(study.targets.position[tgt] - c.position[cam], axis=1)
    outside_dof = (distance < c.d_min[cam]) | (distance > c.d_max[cam])
    assert (outside_dof & r.angle_of_view & r.resolution).sum() > 50
    # environment occlusion: pairs passing every cheap test yet hidden by the mesh
    result = study.visibility(backend="embree", progress=False)
    assert result.stats.survived_cheap_tests - result.matrix.nnz > 50


@pytest.mark.parametrize("name", ["square", "complex1", "hallway", "office_mesh"])
def test_bundled_study_equals_the_reference_loop(name):
    """Grid-aligned bundled studies put many pairs exactly on a condition's boundary (a camera
    at exactly 90° to a pose, on a window edge); the pattern must still match pair for pair."""
    study = camplan.load_study(ENVIRONMENTS / f"{name}.yaml")
    want = _reference(study, values=True)
    result = study.visibility(backend="embree", values="density", progress=False)
    got = result.matrix.toarray()
    mismatched = np.argwhere((got != 0) != (want != 0))
    assert mismatched.size == 0, f"{len(mismatched)} pairs differ: {mismatched[:5].tolist()}"
    np.testing.assert_allclose(got, want, rtol=1e-6)
