"""Every approximation stays within its guarantee against brute force; the distributed split
returns the serial frame bit for bit and degrades gracefully (hypothesis instances)."""

from __future__ import annotations

import concurrent.futures as cf
import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from camplan.errors import StudyError
from camplan.frames import Camera, Requests, satisfaction, total
from camplan.frames.brute import brute_corners
from camplan.frames.distributed import DroppingExecutor, distributed, line_maximum
from camplan.frames.generator import generate
from camplan.frames.grid import grid_levels
from camplan.frames.lattice import (
    build_lattice,
    lattice,
    lattice_bnb,
    layer_values,
    value_exponent,
)
from camplan.frames.metrics import discount, resolution_form
from camplan.frames.multi import (
    candidates,
    coverage,
    multi_exact,
    multi_greedy,
    multi_lattice,
    select_frames,
)
from camplan.frames.sweep import max_covered_point, sweep
from camplan.frames.zoom import vc_ic_ds

SLACK = 1e-9


@st.composite
def instances(draw, discrete: bool):
    """A camera and 1–5 requests, with the degenerate cases of the issue: identical, nested,
    touching the range boundary, a single request."""
    z_min = draw(st.floats(1.0, 3.0))
    z_max = z_min * draw(st.sampled_from([1.0, 1.5, 2.0, 3.0]))
    width = z_min * draw(st.floats(0.0, 8.0))
    height = z_min * draw(st.floats(0.0, 6.0))
    if discrete:
        levels = tuple(np.linspace(z_min, z_max, draw(st.integers(1, 3))))
        camera = Camera(pan=(0.0, width), tilt=(0.0, height), zoom_levels=levels)
    else:
        camera = Camera(pan=(0.0, width), tilt=(0.0, height), zoom=(z_min, z_max))
    vx0, vy0, vx1, vy1 = camera.view()
    n = draw(st.integers(1, 5))
    frames = []
    for _ in range(n):
        z = draw(st.floats(0.3 * z_min, 1.5 * z_max))
        x = draw(st.floats(vx0, vx1))
        y = draw(st.floats(vy0, vy1))
        frames.append([x, y, z])
    frames = np.array(frames)
    kind = draw(st.sampled_from(["random", "identical", "nested", "touching"]))
    if kind == "identical" and n > 1:
        frames[1:] = frames[0]
    elif kind == "nested" and n > 1:
        frames[1] = [frames[0, 0], frames[0, 1], 0.5 * frames[0, 2]]
    elif kind == "touching":
        frames[0, 0] = vx0 + 2.0 * frames[0, 2]  # left edge on the field-of-view boundary
    requests = Requests.from_frames(frames, aspect=camera.aspect)
    u = np.array(draw(st.lists(st.floats(0.0, 3.0), min_size=n, max_size=n)))
    requests = Requests(requests.x0, requests.y0, requests.x1, requests.y1, requests.z, u)
    metric = draw(st.sampled_from(["giom", "iom", "crr", "iou"]))
    b = draw(st.sampled_from([0.5, 1.0, 2.0]))
    weights = np.array(draw(st.lists(st.floats(0.0, 2.0), min_size=n, max_size=n)))
    return requests, camera, metric, b, weights


def reference(requests, camera, metric, b, weights) -> float:
    """The optimum: virtual corners for discrete zoom; for a range the exact VC-IC-DS where it
    applies (not IoU, integer b), else the virtual corners of 25 sizes (a lower bound)."""
    best = brute_corners(requests, camera, metric=metric, b=b, weights=weights, nz=25).value
    if not camera.discrete and metric != "iou" and float(b).is_integer():
        exact = vc_ic_ds(requests, camera, metric=metric, b=b, weights=weights).value
        assert exact >= best - 1e-9 * max(1.0, best)
        best = max(best, exact)
    return best


def check(solution, requests, camera, metric, b, weights, best):
    assert camera.contains(solution.frame)
    exact = total(requests, np.array([solution.frame]), metric, b, weights, camera.aspect)[0]
    assert solution.value == pytest.approx(exact, rel=1e-12, abs=1e-12)
    assert 0.0 <= solution.guarantee <= 1.0
    assert solution.value >= (1.0 - solution.guarantee) * best - SLACK * max(1.0, best)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(discrete=False), st.sampled_from([0.2, 0.35, 0.5]))
def test_lattice_and_bnb_keep_their_guarantee(instance, epsilon):
    requests, camera, metric, b, weights = instance
    best = reference(requests, camera, metric, b, weights)
    plain = lattice(requests, camera, metric=metric, b=b, weights=weights, epsilon=epsilon)
    pruned = lattice_bnb(requests, camera, metric=metric, b=b, weights=weights,
                         epsilon=epsilon)
    for solution in (plain, pruned):
        check(solution, requests, camera, metric, b, weights, best)
    # pruning never loses the lattice optimum's guarantee and never evaluates more nodes
    assert pruned.evaluations <= plain.evaluations
    if metric != "iou":  # the exact top layer ("corners") restores ε
        assert plain.guarantee <= epsilon + 1e-12


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(discrete=True))
def test_distributed_exact_split_is_exact(instance):
    requests, camera, metric, b, weights = instance
    if metric == "iou":
        metric = "giom"
    best = reference(requests, camera, metric, b, weights)
    answer = distributed(requests, camera, metric=metric, b=b, weights=weights)
    check(answer.solution, requests, camera, metric, b, weights, best)
    assert answer.solution.guarantee == 0.0 and not answer.failed
    assert answer.solution.value == pytest.approx(best, rel=1e-9, abs=1e-9)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(discrete=False))
def test_distributed_lattice_split_keeps_its_bound(instance):
    requests, camera, metric, b, weights = instance
    best = reference(requests, camera, metric, b, weights)
    answer = distributed(requests, camera, metric=metric, b=b, weights=weights, clients=3,
                         epsilon=0.3)
    check(answer.solution, requests, camera, metric, b, weights, best)
    assert answer.value_bound >= best - SLACK * max(1.0, best)


def test_fbs_layer_equals_direct_evaluation():
    rng = np.random.default_rng(3)
    frames = np.column_stack([rng.uniform(0, 50, 40), rng.uniform(0, 30, 40),
                              rng.uniform(1, 6, 40)])
    requests = Requests.from_frames(frames)
    camera = Camera(pan=(0.0, 50.0), tilt=(0.0, 30.0), zoom=(2.0, 5.0))
    grid = build_lattice(camera, 0.2, 1.0)
    for metric in ("giom", "iom", "crr"):
        fbs = layer_values(requests, camera, grid.xs, grid.ys, 3.3, metric=metric, b=1.0,
                           weights=None, evaluation="fbs")
        direct = layer_values(requests, camera, grid.xs, grid.ys, 3.3, metric=metric, b=1.0,
                              weights=None, evaluation="direct")
        np.testing.assert_allclose(fbs, direct, rtol=1e-9, atol=1e-9)
    # the compiled box sums on uneven axes (the index guess from the mean spacing is corrected)
    xs = np.sort(np.concatenate([[0.0, 50.0], rng.uniform(0, 50, 9), rng.uniform(0, 2, 4)]))
    ys = np.sort(np.concatenate([[0.0], rng.uniform(0, 30, 6), [29.9, 30.0]]))
    zs = np.array([2.0, 3.7, 5.0])
    table = grid_levels(requests, camera, xs, ys, zs, metric="giom", weights=None)
    for z, layer in zip(zs, table, strict=True):
        direct = layer_values(requests, camera, xs, ys, z, metric="giom", b=1.0,
                              weights=None, evaluation="direct")
        np.testing.assert_allclose(layer, direct, rtol=1e-9, atol=1e-9)


def test_line_maximum_is_the_maximum_along_the_line():
    rng = np.random.default_rng(4)
    requests = Requests.from_frames(np.column_stack([rng.uniform(0, 20, 15),
                                                     rng.uniform(0, 10, 15),
                                                     rng.uniform(1, 3, 15)]))
    k, z_eff, b_eff = resolution_form(requests, "iom", 2.0)
    k = k * discount(z_eff, 2.0, b_eff)
    value, y = line_maximum(requests, k, 7.0, 2.0, (0.0, 10.0), (4.0, 3.0))
    ys = np.linspace(0.0, 10.0, 20001)
    dense = total(requests, np.column_stack([np.full_like(ys, 7.0), ys, np.full_like(ys, 2.0)]),
                  "iom")
    assert value >= dense.max() - 1e-12
    assert value == pytest.approx(total(requests, np.array([[7.0, y, 2.0]]), "iom")[0])


RNG = np.random.default_rng(5)
FRAMES = np.column_stack([RNG.uniform(0, 60, 16), RNG.uniform(0, 40, 16), RNG.uniform(2, 6, 16)])
REQUESTS = Requests.from_frames(FRAMES)
DISCRETE = Camera(pan=(0.0, 60.0), tilt=(0.0, 40.0), zoom_levels=(2.0, 3.0, 4.5))
CONTINUOUS = Camera(pan=(0.0, 60.0), tilt=(0.0, 40.0), zoom=(2.0, 5.0))


@pytest.mark.parametrize("camera", [DISCRETE, CONTINUOUS], ids=["exact", "lattice"])
def test_distributed_is_bit_identical_on_two_workers(camera):
    serial = distributed(REQUESTS, camera, epsilon=0.25)
    with cf.ThreadPoolExecutor(2) as pool:
        threads = distributed(REQUESTS, camera, executor=pool, epsilon=0.25)
    with cf.ProcessPoolExecutor(2) as pool:
        processes = distributed(REQUESTS, camera, executor=pool, epsilon=0.25)
    assert threads.solution == serial.solution == processes.solution
    assert serial.failed == () and serial.lost_fraction == 0.0


def test_exact_split_degrades_gracefully():
    full = distributed(REQUESTS, DISCRETE)
    with DroppingExecutor(range(0, 16, 2)) as pool:
        half = distributed(REQUESTS, DISCRETE, executor=pool)
    assert half.failed == tuple(range(0, 16, 2)) and half.lost_fraction == 0.5
    assert half.solution.value <= full.solution.value
    assert half.value_bound >= full.solution.value  # the bound holds the true optimum
    assert half.solution.guarantee == pytest.approx(1 - half.solution.value / half.value_bound)


def test_lattice_split_degrades_gracefully():
    full = distributed(REQUESTS, CONTINUOUS, clients=8, epsilon=0.2)
    with DroppingExecutor([3]) as pool:
        one = distributed(REQUESTS, CONTINUOUS, executor=pool, clients=8, epsilon=0.2)
    with DroppingExecutor(range(1, 8)) as pool:
        alone = distributed(REQUESTS, CONTINUOUS, executor=pool, clients=8, epsilon=0.2)
    assert one.failed == (3,) and alone.failed == tuple(range(1, 8))
    assert 0 < one.lost_fraction < alone.lost_fraction < 1
    assert full.solution.guarantee <= one.solution.guarantee <= alone.solution.guarantee < 1
    for answer in (one, alone):
        assert answer.value_bound >= full.solution.value


@st.composite
def small_discrete(draw):
    requests, camera, metric, b, weights = draw(instances(discrete=True))
    if metric == "iou":
        metric = "giom"
    return requests, camera, metric, b, weights, draw(st.integers(1, 3))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_discrete())
def test_p_frames_exact_and_greedy(instance):
    requests, camera, metric, b, weights, p = instance
    exact = multi_exact(requests, camera, p, metric=metric, b=b, weights=weights)
    greedy = multi_greedy(requests, camera, p, metric=metric, b=b, weights=weights)
    assert len(exact.frames) == len(greedy.frames) == p
    assert all(camera.contains(f) for f in exact.frames + greedy.frames)
    assert exact.value == pytest.approx(coverage(requests, exact.frames, metric, b, weights))
    frames, _ = candidates(requests, camera, metric, b, 0.5)
    s = satisfaction(requests, frames, metric, b, camera.aspect)
    subsets = itertools.combinations(range(len(frames)), min(p, len(frames)))
    best_on_candidates = max(float(s[list(c)].max(axis=0) @ weights)
                             for c in itertools.islice(subsets, 20000))
    assert exact.value >= best_on_candidates - 1e-9
    assert greedy.value >= (1 - greedy.guarantee) * best_on_candidates - 1e-9
    assert greedy.value <= exact.value + 1e-9
    if p == 1:
        single = brute_corners(requests, camera, metric=metric, b=b, weights=weights)
        assert exact.value == pytest.approx(single.value, rel=1e-9, abs=1e-12)


@st.composite
def small_continuous(draw):
    requests, camera, metric, b, weights = draw(instances(discrete=False))
    if metric == "iou":  # the enumeration's single-frame solver (vc-ic-ds) needs these
        metric = "giom"
    return (requests, camera, metric, max(1.0, b), weights, draw(st.integers(1, 3)),
            draw(st.sampled_from([0.2, 0.35, 0.5])))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_continuous())
def test_p_frames_on_the_lattice_keep_their_certificate(instance):
    requests, camera, metric, b, weights, p, epsilon = instance
    exact = multi_exact(requests, camera, p, metric=metric, b=b, weights=weights)
    approx = multi_lattice(requests, camera, p, metric=metric, b=b, weights=weights,
                           epsilon=epsilon)
    assert len(approx.frames) == p and all(camera.contains(f) for f in approx.frames)
    assert approx.value == pytest.approx(coverage(requests, approx.frames, metric, b, weights),
                                         rel=1e-12, abs=1e-12)
    assert approx.relative_to == "frames" and 0.0 <= approx.guarantee <= 1.0
    slack = SLACK * max(1.0, exact.value)
    assert approx.value <= exact.value + slack
    assert approx.value >= (1.0 - approx.guarantee) * exact.value - slack
    if approx.value > 0:  # the certificate is never better than the lattice's own loss
        loss = build_lattice(camera, epsilon, value_exponent(metric, b)).epsilon
        assert approx.guarantee >= loss - 1e-12


def test_p_frame_surface_picks_and_reports():
    camera = Camera(pan=(0.0, 60.0), tilt=(0.0, 40.0), zoom=(2.0, 6.0))
    requests = Requests.from_frames([[5, 5, 2], [6, 5, 2.2], [55, 35, 2], [54, 36, 2.5]])
    small = select_frames(requests, camera, 2)
    assert small.method == "exact" and small.guarantee == 0.0
    pair = select_frames(requests, camera, 2, method="lattice", epsilon=0.2)
    assert pair.method == "lattice" and pair.relative_to == "frames"
    assert pair.value >= (1.0 - pair.guarantee) * small.value - 1e-12
    assert np.all(pair.satisfaction > 0.5)  # one frame on each group
    assert pair.value == pytest.approx(pair.satisfaction.sum())
    many = select_frames(REQUESTS, CONTINUOUS, 3)
    assert many.method == "lattice" and len(many.frames) == 3
    assert select_frames(REQUESTS, DISCRETE, 3).method == "greedy"
    assert select_frames(requests, camera, 2, b=0.5).method == "lattice"  # vc-ic-ds: integer b


def test_two_frames_serve_two_far_groups():
    camera = Camera(pan=(0.0, 60.0), tilt=(0.0, 40.0), zoom=(2.0, 6.0))
    requests = Requests.from_frames([[5, 5, 2], [6, 5, 2.2], [55, 35, 2], [54, 36, 2.5]])
    one = multi_greedy(requests, camera, 1, epsilon=0.2)
    two = multi_greedy(requests, camera, 2, epsilon=0.2)
    assert two.value > 1.5 * one.value
    per_user = satisfaction(requests, np.array(two.frames)).max(axis=0)
    assert np.all(per_user > 0.5)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(discrete=True), st.sampled_from([0.4, 0.6]))
def test_sweep_keeps_its_guarantee(instance, epsilon):
    requests, camera, metric, b, weights = instance
    if metric == "iou":
        metric = "iom"
    best = reference(requests, camera, metric, b, weights)
    solution = sweep(requests, camera, metric=metric, b=b, weights=weights, epsilon=epsilon)
    check(solution, requests, camera, metric, b, weights, best)


def test_max_covered_point_against_a_dense_count():
    rng = np.random.default_rng(6)
    x0, y0 = rng.uniform(0, 10, (2, 40))
    x1, y1 = x0 + rng.uniform(0.5, 4, 40), y0 + rng.uniform(0.5, 4, 40)
    w = rng.uniform(0.1, 1.0, 40)
    value, x, y = max_covered_point(x0, x1, y0, y1, w)
    inside = (x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1)
    assert value == pytest.approx(w[inside].sum())
    gx, gy = np.meshgrid(np.linspace(0, 14, 281), np.linspace(0, 14, 281), indexing="ij")
    dense = ((x0 <= gx[..., None]) & (gx[..., None] <= x1) & (y0 <= gy[..., None])
             & (gy[..., None] <= y1)) @ w
    assert value >= dense.max() - 1e-12


def test_generator_is_seeded_and_clustered():
    camera = Camera(pan=(0.0, 500.0), tilt=(0.0, 500.0), zoom=(40.0, 80.0))
    one, two = generate(300, camera, 11), generate(300, camera, 11)
    assert np.array_equal(one.x0, two.x0) and np.array_equal(one.z, two.z)
    assert not np.array_equal(one.x0, generate(300, camera, 12).x0)
    centres = np.column_stack([(one.x0 + one.x1) / 2, (one.y0 + one.y1) / 2])
    spread = np.linalg.norm(centres[:, None] - centres[None], axis=2)
    assert np.median(spread) < 0.5 * np.hypot(500, 500)  # four clusters, not uniform
    rects = generate(50, camera, 3, kind="rectangles")
    assert len(rects) == 50 and np.all(rects.x1 > rects.x0)


@pytest.mark.parametrize(("call", "field"), [
    (lambda: sweep(REQUESTS, CONTINUOUS), "camera.zoom"),
    (lambda: sweep(REQUESTS, DISCRETE, metric="iou"), "metric"),
    (lambda: sweep(REQUESTS, DISCRETE, slices=1), "slices"),
    (lambda: multi_greedy(REQUESTS, DISCRETE, 0), "p"),
    (lambda: multi_exact(REQUESTS, DISCRETE, 2), "requests"),  # 16 > MAX_EXACT_N
    (lambda: multi_lattice(REQUESTS, DISCRETE, 2), "camera.zoom"),
    (lambda: multi_lattice(REQUESTS, CONTINUOUS, 0), "p"),
    (lambda: select_frames(REQUESTS, CONTINUOUS, 2, method="nope"), "method"),
    (lambda: lattice(REQUESTS, CONTINUOUS, b=float("inf")), "b"),
])
def test_approximations_refuse_what_they_cannot_bound(call, field):
    with pytest.raises(StudyError) as error:
        call()
    assert error.value.field == field


def test_p_frames_by_enumeration_on_a_zoom_range_are_exact_or_refused():
    # multi_exact is exact (guarantee 0) where its single-frame solver vc-ic-ds is: iom, whose
    # resolution exponent is 2 whatever b says, and giom/crr with an integer b or inf. For a
    # non-integer b neither seed has an exact method, and it refuses instead of answering.
    camera = Camera(pan=(0.0, 40.0), tilt=(0.0, 30.0), zoom=(2.0, 8.0))
    requests = generate(5, camera, 1)
    iom = multi_exact(requests, camera, 2, metric="iom", b=1.5)
    assert iom.guarantee == 0.0 and iom.relative_to == "frames"
    assert iom.value == multi_exact(requests, camera, 2, metric="iom", b=1.0).value
    lattice_frames = multi_lattice(requests, camera, 2, metric="iom", b=1.5, epsilon=0.35)
    assert iom.value >= lattice_frames.value - SLACK * max(1.0, iom.value)
    assert multi_exact(requests, camera, 2, metric="giom", b=float("inf")).guarantee == 0.0
    # auto follows the single-frame rule: exact for b = inf too, the lattice for b = 1.5
    assert select_frames(requests, camera, 2, b=float("inf")).method == "exact"
    assert select_frames(requests, camera, 2, b=1.5).method == "lattice"
    for metric in ("giom", "crr"):
        with pytest.raises(StudyError) as error:
            multi_exact(requests, camera, 2, metric=metric, b=1.5)
        assert error.value.field == "b"
