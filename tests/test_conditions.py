"""The four visibility conditions (DESIGN §1) on constructed camera–target pairs.

Every case builds a tiny environment, a handful of candidates and targets by hand and reads
the visibility matrix (and, for the cheap conditions, :func:`camplan.visibility.explain_pairs`).
Default camera: 2000 × 1000 px, f = 1000 px (90° × 53.1° field of view).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from camplan import CandidateTable, Environment, TargetSamples, visibility_matrix
from camplan.cameras import CameraType
from camplan.environment import EnvironmentSpec, ObstacleSpec
from camplan.visibility import explain_pairs

BACKENDS = ["embree", "fcl"]
CAMERA = CameraType("test", 2000, 1000, 1000.0, 1000.0)
H = 1.5  # camera and target height


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


def square(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def room(*obstacles, size=10.0, wall_height=3.0):
    return Environment.box(size, size, wall_height, obstacles=list(obstacles))


def cameras(positions, yaw=0.0, pitch=0.0, camera=CAMERA):
    positions = np.asarray(positions, float).reshape(-1, 3)
    n = len(positions)
    return CandidateTable(positions, np.broadcast_to(yaw, n), np.broadcast_to(pitch, n),
                          np.zeros(n, int), np.arange(n), [camera])


def facing(target, camera):
    """Pose angle θ of a target at ``target`` looking straight at ``camera``."""
    return math.atan2(camera[1] - target[1], camera[0] - target[0])


def targets(positions, thetas, beta_starts=None, **model):
    """One sample per (position, θ) pair — positions may repeat."""
    positions = np.asarray(positions, float).reshape(-1, 3)
    thetas = np.broadcast_to(np.asarray(thetas, float), len(positions))
    starts = (np.full(len(positions), np.nan) if beta_starts is None
              else np.broadcast_to(np.asarray(beta_starts, float), len(positions)))
    model.setdefault("half_width", 0.1)
    model.setdefault("angle_of_view", np.pi)
    return TargetSamples(positions, thetas, starts, np.ones(len(positions)),
                         np.arange(len(positions)), model.pop("half_width"), **model)


def visible(environment, candidates, samples, backend="embree", **options):
    """Dense (targets × candidates) bool matrix."""
    result = visibility_matrix(environment, candidates, samples, backend=backend,
                               progress=False, **options)
    return result.matrix.toarray() != 0


def one(environment, camera_position, target_position, theta=None, backend="embree",
        yaw=None, pitch=0.0, camera=CAMERA, **model):
    """Is one target (facing the camera unless ``theta``) visible from one camera (aimed at
    it unless ``yaw``)?"""
    c, p = np.asarray(camera_position, float), np.asarray(target_position, float)
    if yaw is None:
        yaw = math.atan2(p[1] - c[1], p[0] - c[0])
    if theta is None:
        theta = facing(p, c)
    result = visible(environment, cameras(c, yaw, pitch, camera), targets(p, theta, **model),
                     backend)
    return bool(result[0, 0])


# ---------------------------------------------------------------------- environment occlusion
def test_obstacle_between_camera_and_target_hides_it(backend):
    env = room(ObstacleSpec(polygon=square(4, 4, 6, 6), height=3.0))
    assert not one(env, [1, 5, H], [9, 5, H], backend=backend)
    # the same pair without the obstacle
    assert one(room(), [1, 5, H], [9, 5, H], backend=backend)
    # a line of sight passing just above the obstacle's corner (y = 6.125 at x = 4)
    assert one(env, [1, 5, H], [9, 8, H], backend=backend)
    # and one clipping the obstacle: y = 5 + 2.5·(x − 1)/8 is 5.94 < 6 at x = 4
    assert not one(env, [1, 5, H], [9, 7.5, H], backend=backend)


def test_obstacle_height_and_base_matter(backend):
    low = ObstacleSpec(polygon=square(4, 4, 6, 6), height=1.0)
    beam_above = ObstacleSpec(polygon=square(4, 4, 6, 6), height=0.5, base=2.0)
    beam_across = ObstacleSpec(polygon=square(4, 4, 6, 6), height=0.6, base=1.2)
    assert one(room(low), [1, 5, H], [9, 5, H], backend=backend)
    assert one(room(beam_above), [1, 5, H], [9, 5, H], backend=backend)
    assert not one(room(beam_across), [1, 5, H], [9, 5, H], backend=backend)
    # a camera above a low obstacle looking down over it
    assert one(room(ObstacleSpec(polygon=square(4, 4, 6, 6), height=1.4)), [1, 5, 2.5],
               [9, 5, 1.0], pitch=-math.atan2(1.5, 8), backend=backend)


def test_boundary_wall_of_an_l_shaped_room_hides_around_the_corner(backend):
    spec = EnvironmentSpec(boundary=[(0, 0), (10, 0), (10, 4), (4, 4), (4, 10), (0, 10)],
                           wall_height=3.0)
    env = Environment.from_spec(spec)
    # (2, 9) → (9, 2) leaves the L through the re-entrant corner's walls
    assert not one(env, [2, 9, H], [9, 2, H], backend=backend)
    # (2, 9) → (2, 1) stays inside the vertical arm
    assert one(env, [2, 9, H], [2, 1, H], backend=backend)
    # (1, 5) → (9, 2) passes the corner (4, 4) on the inside: y = 5 − 3(x − 1)/8 = 3.875 at x=4
    assert one(env, [1, 5, H], [9, 2, H], backend=backend)


def test_a_wall_in_the_middle_hides_everything_behind_it(backend):
    wall = ObstacleSpec(polygon=square(4.9, 0, 5.1, 10), height=3.0)
    env = room(wall)
    rng = np.random.default_rng(0)
    left = np.column_stack([rng.uniform(0.5, 4.5, 20), rng.uniform(0.5, 9.5, 20),
                            np.full(20, H)])
    right = left + np.array([5.0, 0, 0])
    cams = cameras(left, yaw=0.0, camera=CameraType("wide", 4000, 2000, 1000, 1000))
    samples = targets(right, np.pi)
    assert not visible(env, cams, samples, backend).any()
    assert visible(room(), cams, samples, backend).any()


# ---------------------------------------------------------------------- angle of view
def test_target_facing_away_is_not_seen():
    env = room()
    assert one(env, [1, 5, H], [6, 5, H], theta=np.pi)  # facing the camera
    assert not one(env, [1, 5, H], [6, 5, H], theta=0.0)  # facing away
    assert one(env, [1, 5, H], [6, 5, H], theta=np.pi - np.radians(89))  # 89° off: Θ/2 = 90°
    assert not one(env, [1, 5, H], [6, 5, H], theta=np.pi - np.radians(91))


def test_angle_of_view_narrower_than_a_half_plane():
    env = room()
    for off, expected in ((0, True), (44, True), (46, False), (-44, True), (-46, False)):
        theta = np.pi + np.radians(off)
        assert one(env, [1, 5, H], [6, 5, H], theta=theta,
                   angle_of_view=np.radians(90)) is expected, off


def test_angle_of_view_is_the_3d_angle_to_the_camera():
    # Camera 4 m above the target, 3 m away horizontally: α = atan(4/3) = 53.1° even when the
    # target faces the camera's foot point.
    env = room(wall_height=8.0)
    camera = [1.0, 5.0, H + 4.0]
    pitch = -math.atan2(4, 3)
    assert one(env, camera, [4, 5, H], theta=np.pi, pitch=pitch,
               angle_of_view=np.radians(110))  # 53.1° ≤ 55°
    assert not one(env, camera, [4, 5, H], theta=np.pi, pitch=pitch,
                   angle_of_view=np.radians(100))  # 53.1° > 50°


def test_full_circle_angle_of_view_sees_the_back():
    assert one(room(), [1, 5, H], [6, 5, H], theta=0.0, angle_of_view=2 * np.pi)


# ---------------------------------------------------------------------- mutual occlusion
def _occlusion_pattern(env, camera, target, theta, starts, width, backend="embree"):
    """Visibility of one target pose with each occluder start (all samples at one position)
    from one camera aimed at it."""
    c, p = np.asarray(camera, float), np.asarray(target, float)
    k = len(starts)
    samples = TargetSamples(np.repeat(p[None], k, axis=0), np.full(k, theta), starts,
                            np.ones(k), np.zeros(k, int), 0.1, np.pi, 0.0, width)
    yaw = math.atan2(p[1] - c[1], p[0] - c[0])
    return visible(env, cameras(c, yaw), samples, backend)[:, 0].tolist()


def test_occluder_covering_the_line_of_sight_hides_the_target(backend):
    # Target facing the camera: the line of sight lies at Θ/2 = 90° from the start of the angle
    # of view. An occluder of width β_m = 45° starting at 67.5° covers it; one at 0° or 100°
    # does not.
    env = room()
    width = np.radians(45)
    starts = np.radians([0.0, 67.5, 44.0, 46.0, 90.5, 100.0, 135.0])
    expected = [True, False, True, False, True, True, True]
    got = _occlusion_pattern(env, [1, 5, H], [6, 5, H], np.pi, starts, width, backend)
    assert got == expected
    # [44°, 89°) ends just before the sight line at 90°; [46°, 91°) covers it.


def test_occluder_window_is_half_open():
    # [β_s, β_s + β_m): with the sight line at exactly 90° (a camera straight ahead on the −x
    # side of a target facing −x; every angle here is exact in binary), a window ending at 90°
    # leaves it visible, one starting at 90° hides it.
    width = np.pi / 4
    got = _occlusion_pattern(room(), [1, 5, H], [6, 5, H], np.pi, [np.pi / 4, np.pi / 2],
                             width)
    assert got == [True, False]


def test_occluder_angle_is_measured_counter_clockwise_from_the_start_of_the_angle_of_view():
    # The target faces +x (θ = 0); the angle of view runs from θ − 90° = −90° (the −y side)
    # counter-clockwise to +90°. A camera at 45° left of the pose (direction +x+y) lies at 135°
    # from the start; a camera at 45° right (+x−y) lies at 45°.
    env = room()
    width = np.radians(30)
    starts = np.radians([120.0, 30.0])  # [120°, 150°) and [30°, 60°)
    left = _occlusion_pattern(env, [7, 7, H], [5, 5, H], 0.0, starts, width)
    right = _occlusion_pattern(env, [7, 3, H], [5, 5, H], 0.0, starts, width)
    assert left == [False, True]
    assert right == [True, False]


def test_no_modelled_occluder_means_no_mutual_occlusion():
    env = room()
    samples = targets([6, 5, H], np.pi)  # beta_start NaN, occluder_width 0
    assert not samples.mutual_occlusion
    assert visible(env, cameras([1, 5, H]), samples)[0, 0]
    # a NaN start with a width set still hides nothing
    with_width = targets([6, 5, H], np.pi, occluder_width=np.radians(45))
    assert visible(env, cameras([1, 5, H]), with_width)[0, 0]


# ---------------------------------------------------------------------- field of view
def test_target_outside_the_horizontal_field_of_view():
    env = room()
    # camera at (1, 5) facing +x with a 90° field of view: ±45°
    for angle, expected in ((0, True), (40, True), (-40, True), (50, False), (-50, False),
                            (180, False)):
        a = np.radians(angle)
        p = [1 + 4 * math.cos(a), 5 + 4 * math.sin(a), H]
        assert one(env, [1, 5, H], p, yaw=0.0) is expected, angle


def test_target_outside_the_vertical_field_of_view_and_pitch():
    env = room(wall_height=6.0)
    # half vertical field of view atan(500/1000) = 26.6°; target 2 m above at 3 m: 33.7°
    cam, target = [1, 5, 1.0], [4, 5, 3.0]
    assert not one(env, cam, target, yaw=0.0, pitch=0.0)
    assert one(env, cam, target, yaw=0.0, pitch=np.radians(20))
    # pitched down the same target leaves the image
    assert not one(env, cam, target, yaw=0.0, pitch=np.radians(-20))
    # a target 1 m below at 3 m (−18.4°) is inside when level, outside when pitched up 20°
    assert one(env, [1, 5, 2.5], [4, 5, 1.5], yaw=0.0, pitch=0.0)
    assert not one(env, [1, 5, 2.5], [4, 5, 1.5], yaw=0.0, pitch=np.radians(20))


def test_target_behind_the_camera():
    assert not one(room(), [5, 5, H], [2, 5, H], yaw=0.0)


def test_depth_of_field_limits():
    env = room(size=20.0)
    lens = CameraType("dof", 2000, 1000, 1000.0, 1000.0, d_min=2.0, d_max=6.0)
    for distance, expected in ((1.0, False), (1.99, False), (2.01, True), (3.0, True),
                               (5.99, True), (6.01, False), (10.0, False)):
        assert one(env, [1, 5, H], [1 + distance, 5, H], camera=lens) is expected, distance


def test_resolution_threshold_is_strict():
    # a frontal 20 cm target at 10 m with f = 1000 px projects to 20 px
    env = room(size=20.0)
    assert one(env, [1, 5, H], [11, 5, H], min_pixels=19.9)
    assert not one(env, [1, 5, H], [11, 5, H], min_pixels=20.1)
    assert one(env, [1, 5, H], [11, 5, H], min_pixels=0.0)


def test_density_values_are_pixels_per_metre():
    env = room(size=20.0)
    result = visibility_matrix(env, cameras([1, 5, H]), targets([[11, 5, H], [6, 5, H]], np.pi),
                               backend="embree", values="density", progress=False)
    np.testing.assert_allclose(result.matrix.toarray()[:, 0], [100.0, 200.0], rtol=1e-6)


# ---------------------------------------------------------------------- explain_pairs
def test_explain_pairs_reports_each_condition():
    cams = cameras([[1, 5, H], [9, 5, H]], yaw=[0.0, 0.0])
    samples = targets([[6, 5, H], [6, 5, H], [6, 5, H]], [np.pi, 0.0, np.pi],
                      [np.nan, np.nan, np.radians(67.5)], occluder_width=np.radians(45))
    report = explain_pairs(cams, samples, [0, 0, 0, 1], [0, 1, 2, 0])
    # camera 1 faces away from the target (+x, target at −x)
    assert report.depth_of_field_and_fov.tolist() == [True, True, True, False]
    assert report.angle_of_view.tolist() == [True, False, True, False]
    assert report.mutual_occlusion.tolist() == [True, True, False, True]
    np.testing.assert_allclose(report.length_px[:3], 40.0)
    assert report.length_px[3] == 0.0  # behind the camera


def test_cheap_tests_prune_before_casting():
    env = room(ObstacleSpec(polygon=square(4, 4, 6, 6), height=3.0))
    # every camera looks at the wall behind it: nothing passes the field-of-view test
    cams = cameras([[1, 2, H], [1, 5, H], [1, 8, H]], yaw=np.pi)
    samples = targets([[8, 2, H], [8, 5, H], [8, 8, H]], np.pi)
    result = visibility_matrix(env, cams, samples, backend="fcl", progress=False)
    assert result.matrix.nnz == 0
    assert result.stats.survived_cheap_tests == 0 and result.stats.segments_cast == 0
    # facing the targets: all 9 pairs survive the cheap tests, one segment per pair is cast and
    # the obstacle hides the three lines of sight that pass through it
    cams = cameras([[1, 2, H], [1, 5, H], [1, 8, H]], yaw=0.0,
                   camera=CameraType("wide", 4000, 2000, 1000, 1000))
    result = visibility_matrix(env, cams, samples, backend="fcl", progress=False)
    assert result.stats.survived_cheap_tests == 9 and result.stats.segments_cast == 9
    seen = result.matrix.toarray() != 0
    assert not seen[1, 1]
    assert seen[0, 0] and seen[2, 2]


def test_orientations_at_one_position_share_one_segment():
    env = room()
    samples = TargetSamples.product([[6, 5, H]], np.radians([150, 180, 210]), None, 0.1)
    result = visibility_matrix(env, cameras([1, 5, H]), samples, backend="fcl",
                               progress=False)
    assert result.matrix.nnz == 3
    assert result.stats.survived_cheap_tests == 3 and result.stats.segments_cast == 1


# ---------------------------------------------------------------------- end-point tolerance
@pytest.mark.parametrize("offset", [0.0, 0.001, 0.01, 0.05])
def test_camera_on_or_just_off_a_boundary_wall_is_not_hidden_by_it(backend, offset):
    env = room()
    # on the west wall x = 0, looking into the room; targets straight ahead and at a steep
    # angle close to the wall
    cam = [offset, 5, H]
    wide = CameraType("wide", 4000, 2000, 1000.0, 1000.0)  # ±63°
    for target in ([5, 5, H], [2, 8.5, H], [2, 1.5, H]):
        assert one(env, cam, target, backend=backend, yaw=0.0, camera=wide), target


@pytest.mark.parametrize("offset", [0.0, 0.001, 0.01, 0.05])
def test_camera_on_or_just_off_an_obstacle_face_is_not_hidden_by_it(backend, offset):
    env = room(ObstacleSpec(polygon=square(4, 4, 6, 6), height=3.0))
    assert one(env, [6 + offset, 5, H], [9, 5, H], backend=backend)  # east face, looking east
    assert one(env, [5, 4 - offset, H], [5, 1, H], backend=backend)  # south face, looking south
    assert one(env, [6 + offset, 5, H], [8, 1, H], backend=backend)


@pytest.mark.parametrize("gap", [0.001, 0.01, 0.05])
def test_line_of_sight_grazing_an_obstacle_face_is_not_hidden(backend, gap):
    env = room(ObstacleSpec(polygon=square(4, 4, 6, 6), height=3.0))
    # parallel to the north face y = 6 at ``gap`` metres
    assert one(env, [1, 6 + gap, H], [9, 6 + gap, H], backend=backend)
    # a camera on the east face looking north along it
    assert one(env, [6 + gap, 4.5, H], [6 + gap, 9, H], backend=backend)


@pytest.mark.parametrize("gap", [0.0, 0.001, 0.01])
def test_target_right_beside_an_obstacle_is_not_hidden_by_it(backend, gap):
    env = room(ObstacleSpec(polygon=square(4, 4, 6, 6), height=3.0))
    for camera in ([9, 5, H], [9, 1, H], [9, 9, H], [6.5, 9, H]):
        assert one(env, camera, [6 + gap, 5, H], backend=backend), camera  # east face
    # west and south faces too (the backends' fixed nudge points into those faces)
    for camera in ([1, 5, H], [1, 1, H], [3.5, 9, H]):
        assert one(env, camera, [4 - gap, 5, H], backend=backend), camera
    assert one(env, [5, 1, H], [5, 4 - gap, H], backend=backend)
    # but a camera on the far side is hidden
    assert not one(env, [1, 5, H], [6 + gap, 5, H], backend=backend)


def test_tolerance_is_configurable():
    env = room(ObstacleSpec(polygon=square(4, 4, 6, 6), height=3.0))
    # the target's centre sits 5 cm inside the obstacle: hidden with the default 1 mm, seen
    # when the ends are trimmed by 10 cm
    cams, samples = cameras([9, 5, H], np.pi), targets([5.95, 5, H], 0.0)
    assert not visible(env, cams, samples)[0, 0]
    assert visible(env, cams, samples, tolerance=0.1)[0, 0]


# ---------------------------------------------------------------------- openings
def test_an_opening_in_the_boundary_wall_lets_the_line_of_sight_through(backend):
    spec = EnvironmentSpec(boundary=[(0, 0), (10, 0), (10, 10), (0, 10)], wall_height=3.0,
                           openings=[{"segment": [(0, 6), (0, 9)]}])
    env = Environment.from_spec(spec)
    # through the doorway to a target outside the room, and through the wall beside it
    assert one(env, [3, 7.5, H], [-2, 7.5, H], backend=backend)
    assert not one(env, [3, 4, H], [-2, 4, H], backend=backend)
    assert not one(room(), [3, 7.5, H], [-2, 7.5, H], backend=backend)
