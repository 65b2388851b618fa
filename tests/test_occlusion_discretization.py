"""Worst-case mutual occlusion (DESIGN §1, dissertation §3.3): every occluder of width β inside
the angle of view lies inside one of the discretized occluders [s, s + β_m)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camplan import CandidateTable, Environment, TargetSamples, visibility_matrix
from camplan.cameras import CameraType
from camplan.targets import occluder_starts

TWO_PI = 2 * math.pi
EPS = 1e-9

fractions = st.floats(0.01, 0.99, allow_nan=False)


@st.composite
def discretizations(draw, full_circle=False):
    """(Θ, β, β_m) with 0 < β < β_m < Θ ≤ 2π (steps β_m − β not absurdly small)."""
    theta = TWO_PI if full_circle else draw(st.floats(1e-2, TWO_PI, allow_nan=False))
    beta_m = theta * draw(fractions)
    beta = beta_m * draw(fractions)
    return theta, beta, beta_m


def _contains(starts, beta_m, a, beta):
    """Some window [s, s + β_m) holds [a, a + β)."""
    return bool(np.any((starts <= a + EPS) & (a + beta <= starts + beta_m + EPS)))


@settings(max_examples=400, deadline=None)
@given(discretizations(), st.floats(0, 1, allow_nan=False))
def test_every_occluder_inside_the_angle_of_view_lies_in_one_window(config, u):
    theta, beta, beta_m = config
    starts = occluder_starts(theta, beta, beta_m)
    assert starts.ndim == 1 and starts.size >= 1
    if theta < TWO_PI - 1e-12:  # (within 1e-12 of 2π counts as the full circle)
        # every window lies inside the angle of view
        assert starts.min() >= -EPS
        assert starts.max() + beta_m <= theta + EPS
    a = (theta - beta) * u
    assert _contains(starts, beta_m, a, beta), (starts, a)


@settings(max_examples=200, deadline=None)
@given(discretizations())
def test_worst_cases_the_ends_and_every_window_boundary(config):
    theta, beta, beta_m = config
    starts = occluder_starts(theta, beta, beta_m)
    step = beta_m - beta
    # occluders starting at 0, at Θ − β, and just after each window's start (the hardest spots)
    probes = np.concatenate([[0.0, theta - beta], starts + 1e-7, starts + step - 1e-7])
    probes = probes[(probes >= 0) & (probes <= theta - beta)]
    for a in probes:
        assert _contains(starts, beta_m, a, beta), (starts, a)


@settings(max_examples=200, deadline=None)
@given(discretizations())
def test_starts_are_few(config):
    theta, beta, beta_m = config
    starts = occluder_starts(theta, beta, beta_m)
    step = beta_m - beta
    if theta < TWO_PI - 1e-12:
        # one window per β_Δ step, plus the clipped last one
        assert starts.size <= math.ceil((theta - beta_m) / step - 1e-9) + 1
    else:  # the full circle wraps around
        assert starts.size == math.ceil(TWO_PI / step - 1e-9)
    assert np.all(np.diff(starts) > 0)


@settings(max_examples=300, deadline=None)
@given(discretizations(full_circle=True), st.floats(0, 1, exclude_max=True, allow_nan=False))
def test_full_circle_wraps_around(config, u):
    theta, beta, beta_m = config
    starts = occluder_starts(theta, beta, beta_m)
    assert starts.min() >= 0 and starts.max() < TWO_PI
    a = TWO_PI * u  # any start on the circle; the occluder may cross 2π
    # some window [s, s + β_m) (mod 2π) holds [a, a + β): (a − s) mod 2π ≤ β_m − β
    slack = np.mod(a - starts, TWO_PI)
    assert np.any(slack <= beta_m - beta + EPS), (starts, a)


def test_full_circle_occluder_across_zero():
    # β = 30°, β_m = 50°: starts every 20° from 0 to 340°; [350°, 380°) is held by [340°, 390°)
    starts = occluder_starts(TWO_PI, math.radians(30), math.radians(50))
    np.testing.assert_allclose(np.degrees(starts), np.arange(0, 360, 20))
    a = math.radians(350)
    assert np.any(np.mod(a - starts, TWO_PI) <= math.radians(20) + EPS)


def test_figure_3_5_example():
    # β = π/4, β_m = π/2, Θ = π → three windows starting at 0, π/4, π/2
    starts = occluder_starts(math.pi, math.pi / 4, math.pi / 2)
    np.testing.assert_allclose(starts, [0, math.pi / 4, math.pi / 2], atol=1e-12)


def test_last_window_is_clipped_to_the_angle_of_view():
    # Θ = 180°, β = 45°, β_m = 65°: starts 0, 20, …, 100 and the clipped 115°
    starts = np.degrees(occluder_starts(math.pi, math.radians(45), math.radians(65)))
    np.testing.assert_allclose(starts, [0, 20, 40, 60, 80, 100, 115], atol=1e-9)


@pytest.mark.parametrize(("theta", "beta", "beta_m"), [
    (math.pi, 0.5, 0.5),  # β = β_m
    (math.pi, 0.6, 0.5),  # β > β_m
    (math.pi, 0.0, 0.5),  # β = 0
    (math.pi, 0.5, math.pi),  # β_m = Θ
    (1.0, 0.5, 1.5),  # β_m > Θ
])
def test_bad_discretizations_raise(theta, beta, beta_m):
    with pytest.raises(ValueError):
        occluder_starts(theta, beta, beta_m)


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 1, allow_nan=False), st.floats(-1, 1, allow_nan=False))
def test_matrix_guarantee_for_a_continuous_occluder(u, side):
    """End to end, through the matrix: a camera whose line of sight falls inside a real
    occluder [a, a + β) is hidden in every target sample whose discretized occluder holds it
    (there is at least one), so the matrix never counts a sight line a β-wide occluder blocks.
    """
    theta_view, beta, beta_m = math.pi, math.radians(45), math.radians(65)
    starts = occluder_starts(theta_view, beta, beta_m)
    a = (theta_view - beta) * u
    # camera direction relative to the start of the angle of view, inside the real occluder
    relative = a + beta * (0.5 + 0.49 * side)
    pose = 0.0  # target faces +x; the angle of view starts at −90°
    sight = pose - theta_view / 2 + relative
    target = np.array([5.0, 5.0, 1.5])
    camera = target + 3 * np.array([math.cos(sight), math.sin(sight), 0.0])
    yaw = sight + math.pi
    candidates = CandidateTable(camera[None], [yaw], [0.0], [0], [0],
                                [CameraType("c", 2000, 1000, 1000.0, 1000.0)])
    samples = TargetSamples.product(target[None], [pose], starts, 0.1,
                                    angle_of_view=theta_view, occluder_width=beta_m,
                                    guaranteed_occluder=beta)
    seen = visibility_matrix(Environment.box(10, 10, 3), candidates, samples, backend="embree",
                             progress=False).matrix.toarray()[:, 0] != 0
    holding = (starts <= a + EPS) & (a + beta <= starts + beta_m + EPS)
    assert holding.any()
    assert not seen[holding].any()
