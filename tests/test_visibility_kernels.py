"""The fused-kernel builder returns the reference builder's CSR bit for bit, on every bundled
study, on threads, on any tiling, and on pairs that sit exactly on a threshold."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import camplan
from camplan import interrupt
from camplan.cameras import CandidateTable
from camplan.targets import TargetSamples
from camplan.visibility import build, visibility_matrix
from camplan.visibility.reference import reference_matrix
from camplan.visibility.tiles import plan_by_work, plan_tiles

STUDIES = sorted((Path(__file__).resolve().parents[1] / "environments").glob("*.yaml"))


def assert_identical(a, b):
    assert a.shape == b.shape
    assert a.dtype == b.dtype == np.float32
    assert a.indptr.dtype == b.indptr.dtype and a.indices.dtype == b.indices.dtype
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_array_equal(a.data, b.data)


@pytest.fixture(scope="module", params=STUDIES, ids=lambda p: p.stem)
def study(request):
    return camplan.load_study(request.param)


@pytest.mark.parametrize("values", ["binary", "density"])
def test_identical_to_reference_on_bundled_studies(study, values):
    reference, counts = reference_matrix(study.environment, study.candidates, study.targets,
                                         backend="embree", values=values)
    vm = study.visibility(backend="embree", values=values, progress=False, workers=1)
    assert_identical(vm.matrix, reference)
    assert vm.stats.survived_cheap_tests == counts["survived"]
    assert vm.stats.segments_cast == counts["segments"]


def test_threads_and_tilings_give_the_same_matrix():
    study = camplan.load_study(STUDIES[0].parent / "lab.yaml")
    serial = study.visibility(backend="embree", progress=False, workers=1)
    for options in ({"workers": 2, "tile_pairs": 100_000}, {"workers": 2, "tile_pairs": 5_000},
                    {"workers": 1, "tile_pairs": 777}, {"workers": 3, "chunk_size": 7}):
        other = study.visibility(backend="embree", progress=False, **options)
        assert_identical(other.matrix, serial.matrix)
        assert other.stats.chunks > 1


def test_tiles_cover_every_pair_once():
    offsets = np.array([0, 3, 3, 10, 12, 40, 41])
    for pairs in (1, 5, 12, 41, 1000):
        covered = np.zeros((7, 41), dtype=int)
        for tile in plan_tiles(7, offsets, pairs):
            covered[tile.cam_lo:tile.cam_hi, offsets[tile.pos_lo]:offsets[tile.pos_hi]] += 1
        assert (covered == 1).all()


def test_tiles_by_estimated_work_cover_every_pair_once_and_close_at_the_target():
    rng = np.random.default_rng(0)
    work = rng.uniform(0, 10, size=(50, 3))
    spans = [(0, 2), (2, 5), (5, 6)]
    for per_tile in (0.5, 7.0, 40.0, 1e9):
        tiles = plan_by_work(work, spans, per_tile)
        covered = np.zeros((50, 6), dtype=int)
        for tile in tiles:
            covered[tile.cam_lo:tile.cam_hi, tile.pos_lo:tile.pos_hi] += 1
            s = [span[0] for span in spans].index(tile.pos_lo)
            assert work[tile.cam_lo:tile.cam_hi - 1, s].sum() < per_tile  # closed on reaching it
        assert (covered == 1).all()
        assert len(tiles) >= work.sum() / (per_tile + work.max())  # none far above it


def test_work_estimate_skips_positions_beyond_the_depth_of_field(monkeypatch):
    """On a district, most position groups lie beyond a candidate's d_max: the estimate is far
    below candidates × samples yet never below the samples the candidate sees; split over
    threads it is the same, bit for bit."""
    from camplan.visibility import tiles
    from camplan.visibility.tiles import BuildContext, estimate_work

    city = _city(3)
    context = BuildContext(city.environment.mesh, city.candidates, city.targets, "embree", 1e-3,
                           "binary")
    work, spans = estimate_work(context)
    assert work.shape == (len(city.candidates), len(spans))
    assert work.sum() < 0.8 * len(city.candidates) * len(city.targets)
    seen = city.visibility(backend="embree", progress=False, workers=1).matrix.getnnz(axis=0)
    assert (work.sum(axis=1) >= seen).all()
    monkeypatch.setattr(tiles, "ESTIMATE_CANDIDATES", 1)
    split, same_spans = estimate_work(context, workers=3)
    assert same_spans == spans and split.tobytes() == work.tobytes()


def _city(blocks: int):
    import importlib.util
    import tempfile

    spec = importlib.util.spec_from_file_location("make_city", STUDIES[0].parent / "make_city.py")
    make_city = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_city)
    with tempfile.TemporaryDirectory() as folder:
        return camplan.load_study(make_city.write_city(blocks, Path(folder) / "city.yaml"))


def test_pairs_on_a_threshold_are_judged_by_the_reference():
    """Targets exactly on the image edge and orientations exactly side-on: the kernel must
    leave them to the reference conditions, and the matrix must still match."""
    room = camplan.load_study(STUDIES[0].parent / "room10.yaml")
    kind = room.candidates.camera_types[0]
    camera = np.array([[0.5, 5.0, room.targets.position[0, 2]]])
    candidates = CandidateTable(camera, [0.0], [0.0], [0], [0], [kind])
    half = kind.width / 2 / kind.fx
    depth = np.linspace(1.0, 6.0, 11)
    edge = np.column_stack([0.5 + depth, 5.0 - depth * half, np.full(11, camera[0, 2])])
    mirror = edge * [1, -1, 1] + [0, 10.0, 0]
    thetas = np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2, 0.3])
    reference_targets = room.targets
    targets = TargetSamples.product(
        np.concatenate([edge, mirror]), thetas, None, reference_targets.half_width,
        angle_of_view=reference_targets.angle_of_view, min_pixels=reference_targets.min_pixels)
    vm = visibility_matrix(room.environment, candidates, targets, backend="embree",
                           progress=False, workers=1)
    reference, _ = reference_matrix(room.environment, candidates, targets, backend="embree")
    assert vm.stats.undecided > 0
    assert reference.nnz > 0
    assert_identical(vm.matrix, reference)


def test_boxes_just_outside_the_view_are_skipped_and_boxes_just_inside_are_not():
    """Runs of 32 positions (one box each) at a relative offset δ beyond the image's right
    edge (δ < 0: inside; one run behind the camera): the whole-box field-of-view cull skips
    the runs certainly outside, never one the per-position test might accept, and the
    matrix equals the reference's."""
    from camplan.visibility.kernels import BOX, _outside_view, position_boxes
    from camplan.visibility.tiles import BuildContext

    room = camplan.load_study(STUDIES[0].parent / "room10.yaml")
    kind = room.candidates.camera_types[0]
    height = room.targets.position[0, 2]
    camera = np.array([[0.5, 5.0, height]])
    # turned left by half the field of view: the image's right edge looks along +x
    yaw = np.arctan(kind.width / 2 / kind.fx)
    candidates = CandidateTable(camera, [yaw], [0.0], [0], [0], [kind])
    depth = np.linspace(1.0, 6.0, BOX)
    offsets = [-1e-6, -1e-9, -1e-12, 0.0, 1e-12, 1e-9, 1e-6, 1e-3]
    runs = [np.column_stack([0.5 + depth, 5.0 - d * depth, np.full(BOX, height)])
            for d in offsets]
    runs.append(np.column_stack([0.5 - depth / 10, np.full(BOX, 5.0), np.full(BOX, height)]))
    targets = TargetSamples.product(
        np.concatenate(runs), np.array([0.0, np.pi / 2, np.pi]), None,
        room.targets.half_width, angle_of_view=room.targets.angle_of_view,
        min_pixels=room.targets.min_pixels)
    context = BuildContext(room.environment.mesh, candidates, targets, "embree", 1e-3, "binary")
    lo, hi = position_boxes(context.centres)
    cams = context.cameras
    skipped = [_outside_view.py_func(*camera[0], lo[b], hi[b], cams.forward[0], cams.right[0],
                                     cams.up[0], context.fx[0], context.fy[0],
                                     context.half_w[0], context.half_h[0])
               for b in range(len(runs))]
    assert skipped == [d >= 1e-6 for d in offsets] + [True]
    vm = visibility_matrix(room.environment, candidates, targets, backend="embree",
                           progress=False, workers=1)
    reference, _ = reference_matrix(room.environment, candidates, targets, backend="embree")
    assert reference[:3 * 3 * BOX].nnz > 0  # the runs inside are seen
    assert_identical(vm.matrix, reference)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_stop_request_ends_the_build_between_tiles(monkeypatch, workers):
    study = camplan.load_study(STUDIES[0].parent / "lab.yaml")
    ran = []
    real = build.run_tile

    def run_then_stop(context, tile):
        ran.append(tile)
        interrupt.request()
        return real(context, tile)

    monkeypatch.setattr(build, "run_tile", run_then_stop)
    try:
        with pytest.raises(interrupt.Interrupted):
            study.visibility(backend="embree", progress=False, workers=workers, chunk_size=1)
    finally:
        interrupt.clear()
    assert 1 <= len(ran) <= 2 * workers + 1 < len(study.candidates)


def test_segment_shortening_equals_numpys_expressions_bit_for_bit():
    """The compiled shortening gives exactly the float64 → float32 values numpy's
    elementwise expressions give (so Embree sees the same rays as before)."""
    from camplan.visibility.backends import NUDGE, _shortened

    rng = np.random.default_rng(3)
    start = rng.normal(size=(5000, 3)) * rng.uniform(0.01, 300, size=(5000, 1))
    end = start + rng.normal(size=(5000, 3)) * rng.uniform(0, 50, size=(5000, 1))
    end[:50] = start[:50]  # degenerate and too-short segments are dropped
    end[50:100] = start[50:100] + 1e-3
    shift = np.array([-12.5, 3.25, 0.1])
    a, b = start + NUDGE, end + NUDGE
    vector = b - a
    length = np.linalg.norm(vector, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = vector / length[:, None]
    usable = np.flatnonzero(length > 2e-3)
    origin = a + 1e-3 * direction
    for dtype, offset in ((np.float64, np.zeros(3)), (np.float32, shift)):
        got = _shortened(start, end, 1e-3, dtype, offset if dtype == np.float32 else None)
        np.testing.assert_array_equal(got[3], usable)
        for value, expected in ((got[0], origin[usable] - offset),
                                (got[1], direction[usable]), (got[2], length[usable] - 2e-3)):
            assert value.dtype == dtype
            np.testing.assert_array_equal(value, expected.astype(dtype))
    index = rng.integers(0, 5000, size=777)
    got = _shortened(start, end, 1e-3, start_index=index, end_index=index)
    np.testing.assert_array_equal(got[0], _shortened(start[index], end[index], 1e-3)[0])


def test_scratch_buffers_too_small_for_a_tile_resume_and_grow(monkeypatch):
    """Tiles whose survivors overflow the per-thread buffers are finished in several kernel
    passes (and the buffers doubled when one candidate does not fit): same matrix."""
    import threading

    from camplan.visibility import tiles

    study = camplan.load_study(STUDIES[0].parent / "lab.yaml")
    serial = study.visibility(backend="embree", progress=False, workers=1)
    monkeypatch.setattr(tiles, "SCRATCH_ENTRIES", 8)
    monkeypatch.setattr(tiles, "_SCRATCH", threading.local())
    small = study.visibility(backend="embree", progress=False, workers=1)
    assert tiles._SCRATCH.buffers[0].size > 8
    assert_identical(small.matrix, serial.matrix)
    assert small.stats.segments_cast == serial.stats.segments_cast


@pytest.mark.parametrize("values", ["binary", "density"])
def test_a_span_of_the_targets_joined_to_the_scene_gives_the_same_blocks(study, values):
    """What a Dask task runs on — the scene and one span of the targets, each pickled apart,
    joined on the worker — gives each tile the block of the whole context, bit for bit, in
    global numbering; the span travels without the mesh and cameras, the scene without the
    targets."""
    import pickle

    from camplan.visibility.tiles import BuildContext, Tile, run_tile

    context = BuildContext(study.environment.mesh, study.candidates, study.targets, "embree",
                           1e-3, values)
    n_positions, n = len(context.centres), len(study.candidates)
    cuts = np.unique(np.random.default_rng(0).integers(1, n_positions, 3))  # not BOX-aligned
    scene_wire = pickle.dumps(context.scene())
    scene = pickle.loads(scene_wire)
    assert not hasattr(scene, "targets") and len(scene_wire) < len(pickle.dumps(context))
    edges, seen = [0, *cuts.tolist(), n_positions], 0
    for p0, p1 in itertools.pairwise(edges):
        span = context.span(p0, p1)
        span_wire = pickle.dumps(span)
        arrived = pickle.loads(span_wire)
        assert not hasattr(arrived, "cameras") and not hasattr(arrived, "mesh")
        assert len(arrived.targets) == context.offsets[p1] - context.offsets[p0]
        joined = BuildContext.join(scene, arrived)
        for tile in (Tile(0, n, p0, p1), Tile(n // 3, n, p0, p1)):
            ours, whole = run_tile(joined, tile), run_tile(context, tile)
            assert ours.tile == tile and ours.nnz == whole.nnz
            seen += ours.nnz
            for name in ("rows", "cols", "data"):
                a, b = getattr(ours, name), getattr(whole, name)
                assert (a is None) == (b is None)
                if a is not None:
                    assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
        with pytest.raises(ValueError, match="outside"):
            run_tile(joined, Tile(0, n, max(p0 - 1, 0), p1 + 1))
    assert seen > 0


def test_context_and_blocks_travel_compactly_and_arrive_equal():
    """A pickled BuildContext leaves its derived arrays and the targets' weights behind (and
    rebuilds the former); a pickled tile block sends one count per candidate, not per
    nonzero. Both unpickle to equal arrays."""
    import pickle

    from camplan.visibility.tiles import BuildContext, Tile, run_tile

    study = camplan.load_study(STUDIES[0].parent / "lab.yaml")
    context = BuildContext(study.environment.mesh, study.candidates, study.targets, "embree",
                           1e-3, "density")
    copy = pickle.loads(pickle.dumps(context))
    for name, value in vars(context).items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(copy, name), value)
    for name in ("position", "theta", "beta_start", "position_index"):
        np.testing.assert_array_equal(getattr(copy.targets, name), getattr(study.targets, name))
    assert np.isnan(copy.targets.weight).all() and copy.targets.weight.strides == (0,)
    assert len(pickle.dumps(context)) < len(pickle.dumps(study.targets)) + 2**16
    block = run_tile(context, Tile(0, len(study.candidates), 0, len(context.centres)))
    assert block.nnz > 100
    wire = pickle.dumps(block)
    assert len(wire) < block.rows.nbytes + block.data.nbytes + block.cols.nbytes / 2
    back = pickle.loads(wire)
    for name in ("rows", "cols", "data"):
        np.testing.assert_array_equal(getattr(back, name), getattr(block, name))
        assert getattr(back, name).dtype == getattr(block, name).dtype


def test_a_context_sends_repeated_target_fields_once_and_irregular_ones_whole():
    """Every position holding the same orientations: theta and beta_start travel once per
    position, positions and position_index not at all; a position with fewer samples or a
    sample off its centre makes those fields travel whole. Either way the copy is equal bit
    for bit (NaN starts, −0.0 included), and so is a copy of the copy."""
    import pickle

    from camplan.visibility.tiles import BuildContext

    study = camplan.load_study(STUDIES[0].parent / "lab.yaml")
    base = study.targets
    regular = TargetSamples.product(base.positions, np.array([-0.0, 1.0, 2.0]),
                                    np.array([np.nan, 0.5]), base.half_width)
    keep = np.ones(len(regular), bool)
    keep[3] = False  # position 0 loses one sample
    irregular = TargetSamples(regular.position[keep], regular.theta[keep],
                              regular.beta_start[keep], regular.weight[keep],
                              regular.position_index[keep], regular.half_width)
    moved = TargetSamples(regular.position + np.eye(1, len(regular))[0][:, None] * 1e-3,
                          regular.theta, regular.beta_start, regular.weight,
                          regular.position_index, regular.half_width)
    sizes = []
    for targets in (regular, irregular, moved):
        context = BuildContext(study.environment.mesh, study.candidates, targets, "embree",
                               1e-3, "binary")
        wire = pickle.dumps(context)
        sizes.append(len(wire))
        for copy in (pickle.loads(wire), pickle.loads(pickle.dumps(pickle.loads(wire)))):
            for name in ("position", "theta", "beta_start", "position_index"):
                a, b = getattr(copy.targets, name), getattr(targets, name)
                assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
            for name in ("theta_cos", "theta_sin", "view_start"):  # sent or recomputed
                a, b = getattr(copy, name), getattr(context, name)
                assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
            assert copy.offsets.tobytes() == context.offsets.tobytes()
        # the per-sample cosines travel as one position's pattern where every position repeats it
        assert len(context.__getstate__()["per_sample"]) == (3 if targets is not irregular else 0)
    m = len(regular)
    assert sizes[1] > sizes[0] + 0.9 * 16 * m  # theta and beta_start (float64) sent whole
    assert sizes[2] > sizes[0] + 24 * m  # the positions sent whole


def test_assembly_on_threads_fills_the_same_csr(monkeypatch):
    import scipy.sparse as sp

    from camplan.visibility import assembly, tiles

    study = camplan.load_study(STUDIES[0].parent / "lab.yaml")
    context = tiles.BuildContext(study.environment.mesh, study.candidates, study.targets,
                                 "embree", 1e-3, "density")
    blocks = [tiles.run_tile(context, tile) for tile in
              tiles.plan_tiles(len(study.candidates), context.offsets, 20_000)]
    shape = (len(study.targets), len(study.candidates))
    serial = assembly.assemble(blocks, shape)
    expected = sp.csr_matrix((np.concatenate([b.data for b in blocks]),
                              (np.concatenate([b.rows for b in blocks]),
                               np.concatenate([b.cols for b in blocks]))), shape=shape)
    expected.sort_indices()
    assert_identical(serial, expected)
    monkeypatch.setattr(assembly, "ASSEMBLY_NONZEROS", 1)
    for workers in (2, 3, 7):
        assert_identical(assembly.assemble(blocks[::-1], shape, workers=workers), serial)
    monkeypatch.setattr(assembly, "WINDOW_NONZEROS", 97)  # many windows of rows
    for workers in (1, 3):
        assert_identical(assembly.assemble(blocks, shape, workers=workers), serial)
    assert serial.nnz > 1000 and len(blocks) > 5
