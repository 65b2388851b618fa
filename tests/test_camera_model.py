"""Pinhole model (DESIGN §1, eq. 3.3/3.5) against hand-worked cases.

Conventions under test (camplan.cameras.model): yaw from +x towards +y, pitch positive up,
image x grows to the camera's right (right = (sin ψ, −cos ψ, 0)), image y upwards, both in
pixels from the image centre.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from camplan.cameras import CameraTypeSpec
from camplan.cameras.model import (
    CameraType,
    camera_axes,
    in_image,
    pixel_density,
    project,
    projected_length,
    target_segment,
)
from camplan.targets import DORI_DENSITY, TargetSpec

ORIGIN = np.zeros(3)


def _project(point, position=ORIGIN, yaw=0.0, pitch=0.0, fx=1000.0, fy=1000.0):
    x, y, depth = project(np.asarray(point, float), np.asarray(position, float), yaw, pitch,
                          fx, fy)
    return float(x), float(y), float(depth)


# ---------------------------------------------------------------------- axes and projection
def test_axes_are_orthonormal_for_random_poses():
    rng = np.random.default_rng(1)
    yaw = rng.uniform(-np.pi, np.pi, 50)
    pitch = rng.uniform(-np.pi / 2, np.pi / 2, 50)
    forward, right, up = camera_axes(yaw, pitch)
    for a, b in ((forward, right), (forward, up), (right, up)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, b), 0, atol=1e-12)
    for a in (forward, right, up):
        np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1, atol=1e-12)
    # (right, up, −forward) is right-handed: x right, y up, looking along forward.
    np.testing.assert_allclose(np.cross(up, right), forward, atol=1e-12)
    # right is horizontal
    np.testing.assert_allclose(right[:, 2], 0, atol=0)


def test_axes_of_a_camera_facing_plus_x():
    forward, right, up = camera_axes(0.0, 0.0)
    np.testing.assert_allclose(forward, [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(right, [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-15)


def test_point_to_the_left_of_a_camera_facing_plus_x_has_negative_image_x():
    # Facing +x, +y is on the camera's left: x = fx · ⟨X, right⟩ / depth = 1000 · (−1) / 10.
    x, y, depth = _project([10, 1, 0])
    assert x == pytest.approx(-100.0)
    assert y == pytest.approx(0.0)
    assert depth == pytest.approx(10.0)


def test_point_to_the_right_and_above():
    x, y, depth = _project([10, -2, 0.5])
    assert (x, y, depth) == pytest.approx((200.0, 50.0, 10.0))


def test_anisotropic_focal_lengths_scale_each_image_axis():
    x, y, _ = _project([10, -2, 0.5], fx=1000, fy=500)
    assert (x, y) == pytest.approx((200.0, 25.0))


def test_yawed_camera_facing_plus_y():
    # yaw 90°: forward +y, right = (1, 0, 0).
    x, y, depth = _project([1, 5, 0], yaw=np.pi / 2)
    assert (x, y, depth) == pytest.approx((200.0, 0.0, 5.0))


def test_projection_is_translation_invariant():
    c = np.array([3.0, -2.0, 1.5])
    assert _project(c + np.array([10, 1, 0.2]), position=c, yaw=0.3) == pytest.approx(
        _project([10, 1, 0.2], yaw=0.3))


def test_camera_pitched_down_sees_a_point_below_on_its_axis_at_the_image_centre():
    # Camera 3 m up, looking down at a floor point 10 m ahead: pitch = −atan(3/10).
    pitch = -math.atan2(3, 10)
    x, y, depth = _project([10, 0, 0], position=[0, 0, 3], pitch=pitch)
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert depth == pytest.approx(math.hypot(3, 10))


def test_pitch_down_moves_a_level_point_up_the_image():
    # Pitched down 30°: a point level with the camera lies 30° above the axis,
    # y = f · tan 30° = 577.35 px, depth = 10 cos 30°.
    x, y, depth = _project([10, 0, 3], position=[0, 0, 3], pitch=-np.pi / 6)
    assert x == pytest.approx(0.0, abs=1e-9)
    assert y == pytest.approx(1000 * math.tan(np.pi / 6))
    assert depth == pytest.approx(10 * math.cos(np.pi / 6))


def test_projection_broadcasts_cameras_against_points():
    positions = np.array([[0.0, 0, 0], [1.0, 0, 0]])[:, None, :]
    points = np.array([[10.0, 1, 0], [10.0, -1, 0], [5.0, 0, 1]])[None, :, :]
    x, y, depth = project(points, positions, np.zeros((2, 1)), np.zeros((2, 1)), 1000.0,
                          1000.0)
    assert x.shape == y.shape == depth.shape == (2, 3)
    np.testing.assert_allclose(depth, [[10, 10, 5], [9, 9, 4]])
    np.testing.assert_allclose(x, [[-100, 100, 0], [-1000 / 9, 1000 / 9, 0]])
    np.testing.assert_allclose(y, [[0, 0, 200], [0, 0, 250]])


# ---------------------------------------------------------------------- target segment and length
def test_target_segment_end_points():
    # v_P = (cos θ, sin θ, 0); the segment runs along v_P × v_V = (sin θ, −cos θ, 0).
    end1, end2 = target_segment(np.array([1.0, 2.0, 1.5]), 0.0, 0.1)
    np.testing.assert_allclose(end1, [1.0, 1.9, 1.5])
    np.testing.assert_allclose(end2, [1.0, 2.1, 1.5])
    end1, end2 = target_segment(np.array([0.0, 0.0, 0.0]), np.pi / 2, 0.5)
    np.testing.assert_allclose(end1, [0.5, 0, 0], atol=1e-15)
    np.testing.assert_allclose(end2, [-0.5, 0, 0], atol=1e-15)


def _length(centre, theta, half_width=0.1, position=ORIGIN, yaw=0.0, pitch=0.0, f=1000.0):
    return float(projected_length(np.asarray(centre, float), theta, half_width,
                                  np.asarray(position, float), yaw, pitch, f, f))


def test_frontal_20cm_target_at_10m_with_f_1000px_projects_to_20px():
    # Target at (10, 0, 0) facing the camera (θ = π): ends at y = ±0.1, x = ∓10 px.
    assert _length([10, 0, 0], np.pi) == pytest.approx(20.0)
    # Facing away (θ = 0) the segment is the same line: the length alone ignores the pose
    # direction, the angle-of-view condition rejects it.
    assert _length([10, 0, 0], 0.0) == pytest.approx(20.0)


def test_length_halves_with_twice_the_distance():
    assert _length([20, 0, 0], np.pi) == pytest.approx(10.0)


@pytest.mark.parametrize("off_axis_deg", [30.0, 60.0, 80.0])
def test_turned_target_shrinks_by_about_cos(off_axis_deg):
    turned = _length([10, 0, 0], np.pi + np.radians(off_axis_deg))
    # Hand-worked exact value for 60°: ends (10 ∓ 0.0866, ±0.05) → 5.0437 + 4.9571 px.
    assert turned == pytest.approx(20 * math.cos(np.radians(off_axis_deg)), rel=2e-3)
    if off_axis_deg == 60.0:
        s, c = math.sin(np.radians(60)) * 0.1, math.cos(np.radians(60)) * 0.1
        exact = 1000 * c / (10 - s) + 1000 * c / (10 + s)
        assert turned == pytest.approx(exact, rel=1e-12)


def test_edge_on_target_has_almost_zero_length():
    assert _length([10, 0, 0], np.pi / 2) == pytest.approx(0.0, abs=1e-9)


def test_target_behind_the_camera_has_zero_length():
    assert _length([-10, 0, 0], 0.0) == 0.0
    # centre in front, one end behind (segment straddling the camera plane): also 0.
    assert _length([0.05, 0, 0], np.pi / 2, half_width=0.1) == 0.0


def test_fronto_parallel_target_keeps_its_length_off_centre():
    # A frontal segment (parallel to the image plane) keeps its length anywhere in the image:
    # fronto-parallel at depth 10 → 20 px whatever the lateral offset.
    assert _length([10, 3, 0], np.pi) == pytest.approx(20.0)


# ---------------------------------------------------------------------- field of view
def test_in_image_at_the_edges():
    # fx = 1000, width 2000 px → the right image edge is at 45°.
    width, height = 2000, 1000
    eps = 1e-6

    def inside(point):
        x, y, depth = project(np.asarray(point, float), ORIGIN, 0.0, 0.0, 1000.0, 1000.0)
        return bool(in_image(x, y, depth, width, height))

    assert inside([10, 0, 0])
    assert inside([10, -10 + eps, 0]) and not inside([10, -10 - 1e-3, 0])  # right edge
    assert inside([10, 10 - eps, 0]) and not inside([10, 10 + 1e-3, 0])  # left edge
    assert inside([10, 0, 5 - eps]) and not inside([10, 0, 5 + 1e-3])  # top edge (y = 500)
    assert inside([10, 0, -5 + eps]) and not inside([10, 0, -5 - 1e-3])  # bottom edge
    assert not inside([-10, 0, 0])  # behind: x = y = 0 but depth < 0
    assert not inside([0, 1, 0])  # in the camera plane


def test_in_image_exactly_on_the_edge_counts_as_inside():
    assert bool(in_image(np.array(1000.0), np.array(-500.0), np.array(1.0), 2000, 1000))


# ---------------------------------------------------------------------- intrinsics
def test_focal_length_and_pixel_pitch_give_focal_length_in_pixels():
    spec = CameraTypeSpec(name="c", resolution=(1650, 1238), focal_length_mm=8,
                          pixel_pitch_um=5.6)
    camera = CameraType.from_spec(spec)
    assert camera.fx == pytest.approx(8e-3 / 5.6e-6)
    assert camera.fx == pytest.approx(1428.5714, abs=1e-3)
    assert camera.fy == camera.fx
    # 1650 px across at 1428.57 px focal length is the dissertation's ~60° field of view.
    assert np.degrees(camera.hfov) == pytest.approx(60.0, abs=0.05)


def test_hfov_60_with_8mm_and_5p6um_needs_1650px():
    f_px = 8e-3 / 5.6e-6
    width = 2 * f_px * math.tan(np.radians(30))
    assert width == pytest.approx(1650, abs=1)
    camera = CameraType.from_spec(CameraTypeSpec(name="c", resolution=(1650, 1238),
                                                 hfov_deg=60))
    assert camera.fx == pytest.approx(825 / math.tan(np.radians(30)))
    assert camera.fx == pytest.approx(f_px, rel=1e-3)
    assert camera.fy == camera.fx  # square pixels without vfov
    assert np.degrees(camera.hfov) == pytest.approx(60.0)


def test_vfov_sets_fy_independently():
    camera = CameraType.from_spec(CameraTypeSpec(name="c", resolution=(640, 480), hfov_deg=60,
                                                 vfov_deg=45))
    assert camera.fx == pytest.approx(320 / math.tan(np.radians(30)))
    assert camera.fy == pytest.approx(240 / math.tan(np.radians(22.5)))
    assert np.degrees(camera.vfov) == pytest.approx(45.0)


def test_depth_of_field_and_cost_pass_through():
    camera = CameraType.from_spec(CameraTypeSpec(name="c", resolution=(640, 480), hfov_deg=60,
                                                 depth_of_field=(0.5, 12), cost=2.5))
    assert (camera.d_min, camera.d_max, camera.cost) == (0.5, 12.0, 2.5)
    default = CameraType.from_spec(CameraTypeSpec(name="d", resolution=(640, 480),
                                                  hfov_deg=60))
    assert default.d_min == 0 and math.isinf(default.d_max)


# ---------------------------------------------------------------------- DORI
def test_dori_levels_and_thresholds():
    assert DORI_DENSITY == {"detect": 25.0, "observe": 62.5, "recognize": 125.0,
                            "identify": 250.0}
    spec = dict(height=1.5, sampling={"method": "grid", "spacing": 1.0}, size=0.2)
    assert TargetSpec(**spec, dori="observe").threshold_pixels == pytest.approx(12.5)
    assert TargetSpec(**spec, dori="identify").threshold_pixels == pytest.approx(50.0)
    assert TargetSpec(**spec, min_density=100).threshold_pixels == pytest.approx(20.0)
    assert TargetSpec(**spec, min_pixels=5).threshold_pixels == 5
    assert TargetSpec(**spec).threshold_pixels == 0


def test_pixel_density_of_a_frontal_target():
    # 20 px over 0.2 m = 100 px/m: above "observe" (62.5), below "recognize" (125).
    length = _length([10, 0, 0], np.pi)
    density = float(pixel_density(length, 0.1))
    assert density == pytest.approx(100.0)
    assert DORI_DENSITY["observe"] < density < DORI_DENSITY["recognize"]
    # observe needs 12.5 px on a 0.2 m target: reached at 1000 · 0.2 / 12.5 = 16 m.
    assert float(pixel_density(_length([16, 0, 0], np.pi), 0.1)) == pytest.approx(62.5)


# ---------------------------------------------------------------------- eq. 3.3 in 3D
def _image_plane_length(centre, theta, w, c, v_c, f):
    """‖P'_l1 − P'_l2‖ with X' = C − (⟨v_C, O − C⟩ / ⟨v_C, X − C⟩)(X − C), O = C + f v_C."""
    v_v = np.array([0.0, 0.0, 1.0])
    v_p = np.array([math.cos(theta), math.sin(theta), 0.0])
    across = np.cross(v_p, v_v)
    o = c + f * v_c
    images = []
    for x in (centre + w * across, centre - w * across):
        depth = float(np.dot(v_c, x - c))
        if depth <= 0:
            return 0.0
        images.append(c - (np.dot(v_c, o - c) / depth) * (x - c))
    return float(np.linalg.norm(images[0] - images[1]))


def test_eq_3_3_image_plane_form_matches_the_implementation():
    rng = np.random.default_rng(33)
    checked = 0
    for _ in range(300):
        c = rng.uniform(-5, 5, 3)
        yaw, pitch = rng.uniform(-np.pi, np.pi), rng.uniform(-1.2, 1.2)
        v_c = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw),
                        math.sin(pitch)])
        # a target somewhere ahead of the camera, possibly far off-axis
        centre = c + rng.uniform(0.5, 15) * (v_c + rng.normal(0, 0.4, 3))
        theta, w = rng.uniform(0, 2 * np.pi), rng.uniform(0.05, 0.5)
        f = rng.uniform(300, 3000)
        expected = _image_plane_length(centre, theta, w, c, v_c, f)
        got = float(projected_length(centre, theta, w, c, yaw, pitch, f, f))
        assert got == pytest.approx(expected, rel=1e-9, abs=1e-9)
        checked += expected > 0
    assert checked > 200  # most configurations are in front of the camera


def test_projected_length_vectorized_equals_scalar_calls():
    rng = np.random.default_rng(5)
    n = 40
    centre = rng.uniform(-5, 5, (n, 3))
    theta = rng.uniform(0, 2 * np.pi, n)
    position = rng.uniform(-5, 5, (n, 3))
    yaw, pitch = rng.uniform(-np.pi, np.pi, n), rng.uniform(-1, 1, n)
    fx, fy = rng.uniform(500, 2000, n), rng.uniform(500, 2000, n)
    many = projected_length(centre, theta, 0.1, position, yaw, pitch, fx, fy)
    one = [float(projected_length(centre[i], theta[i], 0.1, position[i], yaw[i], pitch[i],
                                  fx[i], fy[i])) for i in range(n)]
    np.testing.assert_allclose(many, one, rtol=1e-13)
