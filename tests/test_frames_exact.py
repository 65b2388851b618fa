"""Every exact frame-selection algorithm equals brute force (000 §4.4, 001 §4.1–4.2).

Instances come from hypothesis on a half-unit lattice, so identical, nested and touching
requests, requests on the range boundary and degenerate (zero-width) ranges are common; n is
small so that brute force is cheap. In all ≥ 1,000 random instances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from camplan import interrupt
from camplan.errors import StudyError
from camplan.frames._plateau import candidate_axes
from camplan.frames.brute import brute, brute_corners, grid_axes
from camplan.frames.corners import corners
from camplan.frames.fixed_size import _certify, _chain, _sweep_batch, fixed_size
from camplan.frames.generator import generate
from camplan.frames.grid import grid, grid_values
from camplan.frames.metrics import discount, resolution_form, total
from camplan.frames.model import Camera, Requests
from camplan.frames.plateau_bounds import ramp_points
from camplan.frames.zoom import METHODS as ZOOM_METHODS

half = st.integers(-12, 12).map(lambda v: 0.5 * v)
length = st.integers(1, 10).map(lambda v: 0.5 * v)
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def requests_(draw, max_n: int = 5):
    n = draw(st.integers(1, max_n))
    rects = []
    for _ in range(n):
        if rects and draw(st.booleans()) and draw(st.booleans()):
            x0, y0, x1, y1 = draw(st.sampled_from(rects))  # identical or nested in one
            if draw(st.booleans()):
                x1, y1 = x0 + 0.5 * (x1 - x0), y0 + 0.5 * (y1 - y0)
        else:
            x0, y0 = draw(half), draw(half)
            x1, y1 = x0 + draw(length), y0 + draw(length)
        rects.append((x0, y0, x1, y1))
    z = [draw(length) for _ in range(n)]
    u = [draw(st.sampled_from([0.0, 0.5, 1.0, 2.0])) for _ in range(n)]
    weights = draw(st.none() | st.lists(st.sampled_from([0.0, 0.25, 1.0, 3.0]),
                                        min_size=n, max_size=n))
    return Requests.from_rects(rects, z=z, u=u), weights


@st.composite
def cameras(draw, discrete: bool):
    x0, y0 = draw(half), draw(half)
    pan = (x0, x0 + draw(st.sampled_from([0.0, 0.5, 2.0, 5.0])))
    tilt = (y0, y0 + draw(st.sampled_from([0.0, 0.5, 2.0, 5.0])))
    if discrete:
        levels = draw(st.lists(length, min_size=1, max_size=3, unique=True))
        return Camera(pan=pan, tilt=tilt, zoom_levels=tuple(levels))
    low = draw(length)
    return Camera(pan=pan, tilt=tilt, zoom=(low, low + draw(st.sampled_from([0.0, 0.5, 2.0]))))


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * (1.0 + abs(b))


def _check(solution, requests, camera, metric, b, weights):
    assert camera.contains(solution.frame)
    value = total(requests, [solution.frame], metric, b, weights, camera.aspect)[0]
    assert solution.value == pytest.approx(value, rel=1e-12, abs=1e-12)


@settings(max_examples=400, **SETTINGS)
@given(requests_(), cameras(discrete=True), st.sampled_from(["giom", "iom", "crr"]),
       st.sampled_from([1.0, 2.0, 0.5, math.inf]))
def test_corners_equals_brute_force_at_the_corners_and_on_a_fine_grid(instance, camera,
                                                                      metric, b):
    requests, weights = instance
    exact = corners(requests, camera, metric=metric, b=b, weights=weights)
    _check(exact, requests, camera, metric, b, weights)
    at_corners = brute_corners(requests, camera, metric=metric, b=b, weights=weights)
    assert _close(exact.value, at_corners.value)
    on_grid = brute(requests, camera, metric=metric, b=b, weights=weights, nx=41, ny=41)
    # the lemma: no point of a fine grid beats the best virtual corner
    assert on_grid.value <= exact.value + 1e-9 * (1 + exact.value)
    by_tables = grid(requests, camera, metric=metric, b=b, weights=weights, nx=41, ny=41)
    assert _close(by_tables.value, on_grid.value)


@settings(max_examples=150, **SETTINGS)
@given(requests_(), cameras(discrete=True))
def test_iou_optimum_is_at_a_virtual_corner_too(instance, camera):
    requests, weights = instance
    at_corners = brute_corners(requests, camera, metric="iou", weights=weights)
    assert _close(corners(requests, camera, metric="iou", weights=weights).value,
                  at_corners.value)
    on_grid = brute(requests, camera, metric="iou", weights=weights, nx=41, ny=41)
    assert on_grid.value <= at_corners.value + 1e-9 * (1 + at_corners.value)


@settings(max_examples=150, **SETTINGS)
@given(requests_(), cameras(discrete=True), st.sampled_from(["giom", "iom", "crr"]))
def test_summed_area_tables_equal_direct_evaluation_everywhere(instance, camera, metric):
    requests, weights = instance
    xs, ys = grid_axes(camera, 9, 7)
    for z in camera.zoom_levels:
        table = grid_values(requests, camera, xs, ys, z, metric=metric, weights=weights)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        frames = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
        direct = total(requests, frames, metric, 1.0, weights).reshape(table.shape)
        np.testing.assert_allclose(table, direct, rtol=1e-9, atol=1e-9)


@settings(max_examples=300, **SETTINGS)
@given(requests_(max_n=4), cameras(discrete=False), st.sampled_from(["giom", "iom", "crr"]),
       st.sampled_from([1.0, 2.0, 3.0, math.inf]))
def test_continuous_zoom_algorithms_agree_and_beat_every_discretisation(instance, camera,
                                                                       metric, b):
    requests, weights = instance
    kwargs = dict(metric=metric, b=b, weights=weights)
    results = {name: method(requests, camera, **kwargs) for name, method in ZOOM_METHODS.items()}
    results["unpruned"] = ZOOM_METHODS["vc-ic"](requests, camera, prune=False, **kwargs)
    best = results["vc-ic-ds"]
    for solution in results.values():
        _check(solution, requests, camera, metric, b, weights)
        assert _close(solution.value, best.value)
    levels = (*np.linspace(*camera.zoom, 9), best.frame.z)
    sampled = Camera(pan=camera.pan, tilt=camera.tilt, zoom_levels=levels)
    discrete = corners(requests, sampled, **kwargs)
    assert discrete.value <= best.value + 1e-9 * (1 + best.value)
    # at z* itself the plateau-vertex optimum is the continuous optimum
    at_z = corners(requests, Camera(pan=camera.pan, tilt=camera.tilt,
                                    zoom_levels=(best.frame.z,)), **kwargs)
    assert _close(at_z.value, best.value)
    on_grid = brute(requests, camera, nx=15, ny=15, nz=15, **kwargs)
    assert on_grid.value <= best.value + 1e-9 * (1 + best.value)


def test_incremental_sweeps_find_the_optimum_at_a_shared_request_zoom():
    requests = Requests(np.array([-2.394600622182508, -3.907482230507106]),
                        np.array([-1.582517582059984, -2.9306116728803295]),
                        np.array([5.420363838831705, 3.907482230507106]),
                        np.array([4.278705763700675, 2.9306116728803295]),
                        np.array([1.953741115253553, 1.953741115253553]), np.zeros(2))
    camera = Camera(pan=(0.0, 0.0), tilt=(0.0, 0.0), zoom=(1.0, 2.0), aspect=(4.0, 3.0))
    kwargs = dict(metric="iom", b=1.0, weights=np.array([1.0, 0.0]))
    # found by hypothesis: request 0's critical z (iom: sqrt(area/12)) lies one ulp below
    # request 1's edge crossings, and the midpoint of that one-ulp segment rounded onto its
    # left end, so the incremental sweeps kept request 0 undiscounted up to z_max
    best = ZOOM_METHODS["bvc"](requests, camera, **kwargs)
    assert best.frame.z == pytest.approx(requests.z[0], rel=1e-12)
    assert best.value == pytest.approx(0.6209356603775437, rel=1e-12)
    for name in ("vc-ic", "vc-ic-ds"):
        for prune in (True, False):
            solution = ZOOM_METHODS[name](requests, camera, prune=prune, **kwargs)
            assert _close(solution.value, best.value), (name, prune)


@st.composite
def near_ties(draw):
    """Critical z's that coincide or are one ulp apart, zero weights, single-point ranges.

    Every request's desired size is one shared z give or take an ulp, and about half the
    rectangles are frames of that size centred on the range's corner (their edge crossings,
    and iom's sqrt(area/12), fall within rounding of it); the others are frames of any size,
    so a request's last event can be its discount's, right before another's (the miss the
    incremental sweeps had: a one-ulp segment whose midpoint rounded onto its left end)."""
    x, y = draw(st.floats(-5.0, 5.0)), draw(st.floats(-5.0, 5.0))
    pan = (x, x + draw(st.sampled_from([0.0, 0.0, 0.5, 2.0])))
    tilt = (y, y + draw(st.sampled_from([0.0, 0.0, 0.5, 2.0])))
    z_min = draw(st.floats(0.5, 3.0))
    camera = Camera(pan=pan, tilt=tilt, zoom=(z_min, z_min * draw(st.sampled_from([1.5, 2.0]))))
    shared = draw(st.floats(*camera.zoom))
    frames = []
    for _ in range(draw(st.integers(2, 4))):
        size = shared if draw(st.booleans()) else draw(st.floats(0.3 * z_min, 2.5 * z_min))
        centre = (x, y) if draw(st.booleans()) else (draw(st.floats(x - 4.0, x + 4.0)),
                                                     draw(st.floats(y - 3.0, y + 3.0)))
        frames.append((*centre, size))
    rects = Requests.from_frames(frames)
    ulps = np.array(draw(st.lists(st.sampled_from([-1, 0, 1]), min_size=len(frames),
                                  max_size=len(frames))))
    requests = Requests(rects.x0, rects.y0, rects.x1, rects.y1,
                        shared + ulps * np.spacing(shared), rects.u)
    weights = draw(st.lists(st.sampled_from([0.0, 1.0]), min_size=len(frames),
                            max_size=len(frames)))
    return requests, camera, np.array(weights)


@settings(max_examples=300, **SETTINGS)
@given(near_ties(), st.sampled_from(["iom", "giom", "crr"]), st.sampled_from([1.0, 2.0, math.inf]))
def test_incremental_sweeps_equal_bvc_on_near_ties_zero_weights_and_point_ranges(instance,
                                                                                metric, b):
    requests, camera, weights = instance
    kwargs = dict(metric=metric, b=b, weights=weights)
    best = ZOOM_METHODS["bvc"](requests, camera, prune=False, **kwargs)
    # independent of the sweep: the plateau-vertex optimum at every request's critical z
    _, z_eff, _ = resolution_form(requests, metric, b, weights, camera.aspect)
    levels = np.unique(np.clip([*z_eff, *camera.zoom], *camera.zoom))
    fixed = corners(requests, Camera(pan=camera.pan, tilt=camera.tilt, zoom_levels=levels),
                    **kwargs)
    assert fixed.value <= best.value + 1e-9 * (1.0 + best.value)
    for name in ("vc-ic", "vc-ic-ds"):
        for prune in (True, False):
            solution = ZOOM_METHODS[name](requests, camera, prune=prune, **kwargs)
            assert _close(solution.value, best.value), (name, prune)


def test_degenerate_cases_by_hand():
    camera = Camera(pan=(0, 10), tilt=(0, 5), zoom_levels=(1.0, 2.0))
    one = Requests.from_frames([[3, 2, 1]])
    assert corners(one, camera).frame == (3, 2, 1) and corners(one, camera).value == 1.0
    same = Requests.from_frames([[3, 2, 1]] * 4)
    assert corners(same, camera).value == pytest.approx(4.0)
    # a request beyond the pan range: the frame stops at the boundary, the corner lemma holds
    edge = Requests.from_frames([[12, 2, 1]])
    solution = corners(edge, camera)
    assert solution.frame.x == 10 and camera.contains(solution.frame)
    continuous = Camera(pan=(0, 10), tilt=(0, 5), zoom=(0.5, 3))
    for method in ZOOM_METHODS.values():
        assert method(one, continuous).value == pytest.approx(1.0)
        assert method(edge, continuous).frame.x == pytest.approx(10)


def test_unsupported_combinations_are_one_line_errors():
    requests = Requests.from_frames([[0, 0, 1]])
    discrete = Camera(pan=(0, 1), tilt=(0, 1), zoom_levels=(1.0,))
    continuous = Camera(pan=(0, 1), tilt=(0, 1), zoom=(1, 2))
    cases = [
        (lambda: corners(requests, continuous), "camera.zoom: corners needs zoom_levels"),
        (lambda: ZOOM_METHODS["bvc"](requests, discrete), "camera.zoom_levels:"),
        (lambda: ZOOM_METHODS["vc-ic"](requests, continuous, b=1.5), "b: the continuous"),
        (lambda: ZOOM_METHODS["vc-ic-ds"](requests, continuous, metric="iou"), "metric: iou"),
        (lambda: grid(requests, discrete, metric="iou"), "metric: iou"),
        (lambda: fixed_size(requests, continuous), "camera.zoom: fixed-size needs zoom_levels"),
        (lambda: fixed_size(requests, discrete, metric="iou"), "metric: iou is not bilinear"),
        (lambda: fixed_size(requests, discrete, batch=0), "batch: must be an integer"),
    ]
    for call, message in cases:
        with pytest.raises(StudyError) as error:
            call()
        assert str(error.value).startswith(message)


def test_a_stop_request_interrupts_between_chunks():
    requests = Requests.from_frames([[0, 0, 1], [1, 1, 2]])
    discrete = Camera(pan=(0, 1), tilt=(0, 1), zoom_levels=(1.0, 2.0))
    continuous = Camera(pan=(0, 1), tilt=(0, 1), zoom=(1, 2))
    interrupt.request()
    try:
        for call in (lambda: brute(requests, discrete), lambda: grid(requests, discrete),
                     lambda: corners(requests, discrete),
                     lambda: fixed_size(requests, discrete),
                     lambda: ZOOM_METHODS["vc-ic-ds"](requests, continuous)):
            with pytest.raises(interrupt.Interrupted):
                call()
    finally:
        interrupt.clear()
    assert corners(requests, discrete).value > 0


@settings(max_examples=150, **SETTINGS)
@given(requests_(max_n=6), cameras(discrete=True), st.sampled_from(["giom", "iom", "crr"]),
       st.sampled_from([1.0, 2.0, 0.5, math.inf]), st.sampled_from([None, 1, 2, 3]),
       st.booleans())
def test_fixed_size_sweep_equals_brute_force_at_the_corners(instance, camera, metric, b, batch,
                                                            prune):
    requests, weights = instance
    kwargs = dict(metric=metric, b=b, weights=weights)
    solution = fixed_size(requests, camera, batch=batch, prune=prune, **kwargs)
    _check(solution, requests, camera, metric, b, weights)
    assert _close(solution.value, brute_corners(requests, camera, **kwargs).value)


@pytest.mark.parametrize("seed", range(3))
def test_fixed_size_sweep_equals_corners_on_the_seeds_generator(seed):
    # enough lines per batch and x events between queries that the hull is reused and its
    # certificates fail mid-batch; two sizes of frame-shaped and of satellite requests
    camera = Camera(pan=(0, 200), tilt=(0, 120), zoom_levels=(15.0, 30.0))
    for kind in ("frames", "rectangles"):
        requests = generate(150, camera, seed, kind=kind, size=(5.0, 30.0))
        weights = np.random.default_rng(seed).uniform(0.0, 2.0, len(requests))
        for metric, b in (("giom", 1.0), ("crr", 2.0), ("iom", 1.0)):
            kwargs = dict(metric=metric, b=b, weights=weights)
            value = corners(requests, camera, **kwargs).value
            for prune in (True, False):
                assert _close(fixed_size(requests, camera, prune=prune, **kwargs).value, value)


@settings(max_examples=200, **SETTINGS)
@given(st.integers(2, 12), st.integers(0, 2**32 - 1), st.booleans())
def test_kinetic_hull_answers_every_direction_until_its_certificates_fail(size, seed, lattice):
    rng = np.random.default_rng(seed)
    eta = np.cumsum(rng.integers(1, 3, size)).astype(float)
    draw = (lambda: rng.integers(-3, 4, size).astype(float)) if lattice else \
        (lambda: rng.normal(size=size))
    d, w = draw(), draw()  # point j is at height w_j + x·d_j
    chain, height = np.empty(size, np.int64), np.empty(size)
    h = _chain(eta, d, w, 0.0, chain, height)
    valid = _certify(eta, d, 0.0, chain[:h], height)
    assert chain[0] == 0 and chain[h - 1] == size - 1 and valid >= 0.0
    later = [0.0, 0.5 * valid, valid] if np.isfinite(valid) else [0.0, 1.0, 100.0]
    for x in later:
        for u in (-3.0, -0.5, 0.0, 0.7, 2.0):
            values = u * eta + w + x * d
            assert values[chain[:h]].max() >= values.max() - 1e-9 * (1 + abs(values).max())
    if np.isfinite(valid):  # just past the first failure the hull is another one (a point
        # leaves or joins it; with linear motion none comes back, 002 Lemma 4.2(a))
        after = np.empty(size, np.int64)
        count = _chain(eta, d, w, valid + 1e-7 * (1.0 + valid), after, height)
        assert set(after[:count]) != set(chain[:h])


@settings(max_examples=50, **SETTINGS)
@given(requests_(max_n=8), st.sampled_from([0.5, 1.0, 2.0]))
def test_a_batch_sweep_between_two_queries_misses_no_line(instance, z):
    # one rebuild at the first query and, when no local event falls between, only the
    # kinetic certificates make the second query see a line that rose onto the hull
    requests, weights = instance
    camera = Camera(pan=(-6, 6), tilt=(-6, 6), zoom_levels=(z,))
    k, z_eff, b_eff = resolution_form(requests, "giom", 1.0, weights, camera.aspect)
    k = k * discount(z_eff, np.float64(z), b_eff)
    xs, ys = candidate_axes(requests, camera, z)
    xp, sign, owner = ramp_points(requests.x0, requests.x1, 2.0 * z)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    frames = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
    values = total(requests, frames, "giom", 1.0, weights).reshape(gx.shape)
    for size in (2, 3, 4):
        for start in range(max(ys.size - size + 1, 1)):
            lines = slice(start, start + size)
            for a in range(xs.size - 1):
                for b in range(a + 1, min(a + 4, xs.size)):
                    found = _sweep_batch(ys[lines], requests.y0, requests.y1, 1.5 * z, k,
                                         xp, sign, owner, xs[[a, b]], np.full(2, np.inf),
                                         -np.inf)[0]
                    assert _close(found, values[[a, b], lines].max())


def test_fixed_size_degenerate_cases_by_hand():
    camera = Camera(pan=(0, 10), tilt=(0, 5), zoom_levels=(1.0, 2.0))
    one = Requests.from_frames([[3, 2, 1]])
    assert fixed_size(one, camera).frame == (3, 2, 1) and fixed_size(one, camera).value == 1.0
    assert fixed_size(Requests.from_frames([[3, 2, 1]] * 4), camera).value == pytest.approx(4)
    edge = fixed_size(Requests.from_frames([[12, 2, 1]]), camera)  # beyond the pan range
    assert edge.frame.x == 10 and camera.contains(edge.frame) and edge.value > 0
    point = Camera(pan=(1, 1), tilt=(2, 2), zoom_levels=(1.0,))  # one reachable centre
    nested = Requests.from_rects([[0, 0, 4, 4], [1, 1, 2, 2]])
    assert fixed_size(nested, point).frame == (1, 2, 1)
    assert _close(fixed_size(nested, point).value, brute_corners(nested, point).value)
    nobody = fixed_size(one, camera, weights=[0.0])  # nothing to gain anywhere: value 0
    assert nobody.value == 0.0 and camera.contains(nobody.frame)
