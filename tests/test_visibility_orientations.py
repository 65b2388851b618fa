"""The kernel's closed-form orientation stage (angle of view and ‖l'‖ > T of every orientation
at one position, :func:`camplan.visibility.kernels._orientation_states`) never contradicts the
reference conditions: on random cameras and targets, and on samples placed exactly on either
threshold, every sample it decides is decided as :mod:`camplan.visibility.conditions` decides
it, and only samples within a hair of a threshold are left to the per-sample test."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from camplan.cameras.model import camera_axes, projected_length_with_axes
from camplan.targets import TargetSamples
from camplan.visibility.conditions import angle_of_view_ok
from camplan.visibility.kernels import _EXACT, _FAIL, _PASS, _orientation_states


def _reference(centre, thetas, half_width, aov, min_pixels, camera, axes, fx, fy):
    """(angle of view ok, ‖l'‖ (px), ‖l'‖ > T), each (K,), by the reference conditions."""
    targets = TargetSamples.product(centre[None], thetas, None, half_width, angle_of_view=aov,
                                    min_pixels=min_pixels)
    k = len(thetas)
    index = np.arange(k)
    aov_ok = angle_of_view_ok(targets, index, np.tile(camera - centre, (k, 1)))
    forward, right, up = (np.tile(a, (k, 1)) for a in axes)
    length = projected_length_with_axes(targets.position, targets.theta, half_width,
                                        np.tile(camera, (k, 1)), forward, right, up,
                                        np.full(k, fx), np.full(k, fy))
    return aov_ok, length, length > targets.min_pixels


def _states(centre, thetas, half_width, aov, min_pixels, camera, axes, fx, fy):
    states = np.full(len(thetas), -1, np.int8)
    t = camera - centre
    cos_limit = float(np.cos(aov / 2) - 1e-12)  # as the build context gives it
    n_pass, n_exact = _orientation_states(0, len(thetas), t[0], t[1], t[2], *axes, fx, fy,
                                          cos_limit, half_width, min_pixels, np.cos(thetas),
                                          np.sin(thetas), states)
    assert n_pass == (states == _PASS).sum() and n_exact == (states == _EXACT).sum()
    assert np.isin(states, [_PASS, _FAIL, _EXACT]).all()
    return states


unit = st.floats(-1.0, 1.0)


@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_decided_samples_agree_with_the_reference(data):
    camera = np.array([data.draw(st.floats(-20, 20)), data.draw(st.floats(-20, 20)),
                       data.draw(st.floats(0, 5))])
    yaw, pitch = data.draw(st.floats(-np.pi, np.pi)), data.draw(st.floats(-1.4, 1.4))
    axes = tuple(a.astype(float) for a in camera_axes(np.array(yaw), np.array(pitch)))
    fx = data.draw(st.floats(20, 5000))
    fy = fx * data.draw(st.floats(0.5, 2))
    # a target roughly ahead (sometimes beside or behind), at 2 cm to 60 m
    direction = axes[0] + data.draw(st.floats(0, 3)) * np.array(
        [data.draw(unit), data.draw(unit), data.draw(unit)])
    distance = data.draw(st.floats(0.02, 60))
    centre = camera + distance * direction / max(np.linalg.norm(direction), 1e-9)
    half_width = data.draw(st.floats(0.005, 1.0))
    thetas = np.array(data.draw(st.lists(st.floats(-7, 7), min_size=1, max_size=24)))
    aov = data.draw(st.floats(0.01, 2 * np.pi))
    min_pixels = data.draw(st.one_of(st.just(0.0), st.floats(0, 200)))
    # boundary cases: the angle of view through sample 0, the threshold at sample 0's length
    aov_ok, length, _ = _reference(centre, thetas, half_width, aov, min_pixels, camera, axes,
                                   fx, fy)
    t = camera - centre
    cos_alpha = (np.cos(thetas[0]) * t[0] + np.sin(thetas[0]) * t[1]) / np.linalg.norm(t)
    if data.draw(st.booleans()) and abs(cos_alpha) < 1 - 1e-9:
        aov = float(2 * np.arccos(cos_alpha + 1e-12))
    if data.draw(st.booleans()):
        min_pixels = float(length[0] * data.draw(st.sampled_from([1.0, 1 + 1e-15, 1 - 1e-15])))
    aov_ok, length, long_enough = _reference(centre, thetas, half_width, aov, min_pixels, camera,
                                             axes, fx, fy)
    states = _states(centre, thetas, half_width, aov, min_pixels, camera, axes, fx, fy)
    seen = aov_ok & long_enough
    assert seen[states == _PASS].all()
    assert not seen[states == _FAIL].any()
    # and it decides all but the samples at a threshold, where the closed form applies
    base_f = -(t @ axes[0])
    if base_f - half_width * (abs(axes[0][0]) + abs(axes[0][1])) > np.linalg.norm(t) / 64:
        cos_alpha = (np.cos(thetas) * t[0] + np.sin(thetas) * t[1]) / np.linalg.norm(t)
        clear = (np.abs(cos_alpha - (np.cos(aov / 2) - 1e-12)) > 1e-6) & (
            np.abs(length - min_pixels) > 1e-6 * (length + min_pixels + 1))
        assert (states[clear] != _EXACT).all()


def test_dense_room10_like_positions_are_decided_by_the_closed_form():
    """Cameras at target height looking across a room, 16 orientations per position: every
    sample is decided without the per-sample test, and as the reference decides it."""
    rng = np.random.default_rng(1)
    thetas = np.arange(16) * np.pi / 8
    decided = tested = 0
    for _ in range(200):
        camera = np.array([0.05, rng.uniform(0, 10), 1.5])
        axes = tuple(a.astype(float) for a in camera_axes(np.array(rng.uniform(-1, 1)),
                                                             np.array(0.0)))
        centre = np.array([rng.uniform(0.5, 10), rng.uniform(0, 10), 1.5])
        if (centre - camera) @ axes[0] < 0.2:
            continue
        args = (centre, thetas, 0.1, np.pi, 5.0, camera, axes, 1428.6, 1428.6)
        states = _states(*args)
        aov_ok, _, long_enough = _reference(*args)
        np.testing.assert_array_equal(states == _PASS, aov_ok & long_enough)
        decided += (states != _EXACT).sum()
        tested += len(thetas)
    assert tested > 16 * 50 and decided >= 0.99 * tested


@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_clear_cut_position_test_agrees_with_the_reference(data):
    """:func:`_position_quick` (no square root or division) decides depth of field and field
    of view as :func:`~camplan.visibility.conditions.position_stage` does, on random points
    and on points placed exactly on an image edge or at d_min / d_max."""
    from camplan.cameras import CandidateTable
    from camplan.cameras.model import CameraType
    from camplan.visibility.conditions import CameraArrays, position_stage
    from camplan.visibility.kernels import _UNSURE, _position_quick

    yaw, pitch = data.draw(st.floats(-np.pi, np.pi)), data.draw(st.floats(-1.4, 1.4))
    camera = np.array([data.draw(st.floats(-20, 20)), data.draw(st.floats(-20, 20)),
                       data.draw(st.floats(0, 5))])
    focal = data.draw(st.floats(100, 10000))
    kind = CameraType("c", data.draw(st.integers(2, 4000)), data.draw(st.integers(2, 4000)),
                      focal, focal * data.draw(st.floats(0.5, 2)), data.draw(st.floats(0, 2)),
                      data.draw(st.one_of(st.just(np.inf), st.floats(2, 40))))
    candidates = CandidateTable(camera[None], [yaw], [pitch], [0], [0], [kind])
    cameras = CameraArrays.of(candidates)
    f, r, u = cameras.forward[0], cameras.right[0], cameras.up[0]
    fx, fy = float(cameras.fx[0]), float(cameras.fy[0])
    half_w, half_h = float(cameras.width[0]) / 2, float(cameras.height[0]) / 2
    depth = data.draw(st.floats(-5, 50))
    x, y = data.draw(st.floats(-1.5, 1.5)) * half_w, data.draw(st.floats(-1.5, 1.5)) * half_h
    edge = data.draw(st.sampled_from(["none", "x", "y", "d_min", "d_max"]))
    if edge == "x":
        x = np.copysign(half_w, x)
    elif edge == "y":
        y = np.copysign(half_h, y)
    point = camera + depth * f + depth * (x / fx) * r + depth * (y / fy) * u
    offset = point - camera
    if edge in ("d_min", "d_max") and np.isfinite(getattr(kind, edge)) and (
            np.linalg.norm(offset) > 1e-6):
        point = camera + offset * (getattr(kind, edge) / np.linalg.norm(offset))
    o = point - camera
    state = _position_quick(o[0], o[1], o[2], f, r, u, fx, fy, half_w, half_h,
                            float(cameras.d_min[0]), float(cameras.d_max[0]))
    if state != _UNSURE:
        assert bool(state == _PASS) == position_stage(cameras, np.array([0]), point[None])[0]


def test_clear_cut_position_test_decides_clear_points():
    """Points well inside the image and the depth of field pass, points well outside fail,
    without the exact test."""
    from camplan.visibility.kernels import _position_quick

    f, r, u = np.array([1.0, 0, 0]), np.array([0, -1.0, 0]), np.array([0, 0, 1.0])
    args = (f, r, u, 1000.0, 1000.0, 800.0, 600.0, 0.5, 30.0)
    assert _position_quick(10.0, 1.0, 1.0, *args) == _PASS
    for outside in ((-10.0, 1.0, 1.0), (10.0, 9.0, 1.0), (10.0, 1.0, 7.0), (40.0, 0, 0),
                    (0.2, 0, 0)):
        assert _position_quick(*outside, *args) == _FAIL


def test_samples_off_their_centre_take_the_per_sample_path_and_match_the_reference():
    """Positions whose samples do not all sit at the centre (here every third sample is
    lifted by 1 cm) are tested sample by sample; the matrix still equals the reference's,
    with mutual occlusion (lab) and without (room10)."""
    from pathlib import Path

    import camplan
    from camplan.visibility import visibility_matrix
    from camplan.visibility.reference import reference_matrix

    environments = Path(__file__).resolve().parents[1] / "environments"
    for name in ("lab", "room10"):
        study = camplan.load_study(environments / f"{name}.yaml")
        base = study.targets
        position = base.position.copy()
        position[::3, 2] += 0.01
        targets = TargetSamples(position, base.theta, base.beta_start, base.weight,
                                base.position_index, base.half_width, base.angle_of_view,
                                base.min_pixels, base.occluder_width, base.guaranteed_occluder,
                                base.region)
        built = visibility_matrix(study.environment, study.candidates, targets,
                                  backend="embree", progress=False, workers=1).matrix
        reference, _ = reference_matrix(study.environment, study.candidates, targets,
                                        backend="embree")
        assert reference.nnz > 0
        for field in ("indptr", "indices", "data"):
            np.testing.assert_array_equal(getattr(built, field), getattr(reference, field))
