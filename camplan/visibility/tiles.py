"""Candidate × position tiles of the visibility build: planning, one tile's work, assembly.

A tile is a block of candidates [cam_lo, cam_hi) × a block of target positions
[pos_lo, pos_hi). Its work — the fused cheap tests, the reference for the pairs the kernel
leaves undecided, one occlusion segment per surviving (candidate, position) — depends only on
the tile and on a :class:`BuildContext`, so tiles can run in any order, on threads or on Dask
workers, and their sparse blocks assemble into the same CSR (:mod:`.assembly`).
"""

from __future__ import annotations

import hashlib
import itertools
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import trimesh

from camplan.cameras import CandidateTable
from camplan.cameras.model import pixel_density, projected_length_with_axes
from camplan.targets import TargetSamples
from camplan.visibility.backends import OcclusionBackend, make_backend
from camplan.visibility.conditions import CameraArrays, orientation_stage, position_stage
from camplan.visibility.kernels import (
    BOX,
    candidate_work,
    cheap_tests_tile,
    merge_runs,
    position_boxes,
    visible_pairs,
)
from camplan.visibility.wire import bits_equal, pack, unpack

#: Candidate × target-sample pairs per tile by default: about 0.1 s of cheap tests on one core,
#: so a stop request is honoured within a fraction of a second.
DEFAULT_TILE_PAIRS = 1 << 22
#: Most tiles one build hands a scheduler (Dask's per-task overhead is ~1 ms).
MAX_TILES = 100_000
#: About the most target samples in one tile column (a span ends at a position): a
#: candidate's share of a larger target set is split over several tiles. On Dask a task's
#: span of the targets is what a worker holds (about 72 B per sample with its derived
#: arrays), so a worker's memory is flat in the number of targets beyond it; and a span's
#: positions stay in a core's cache while the kernel runs a candidate over them (20 × 20
#: district, 1 thread, runs alternating: about 14 % less kernel CPU than with 2^20).
SPAN_SAMPLES = 1 << 17
#: About how many groups of consecutive positions the work estimate judges per candidate.
WORK_GROUPS = 256
#: Fewest candidates per thread of the work estimate.
ESTIMATE_CANDIDATES = 4096


@dataclass(frozen=True)
class Tile:
    """Candidates [cam_lo, cam_hi) × target positions [pos_lo, pos_hi)."""

    cam_lo: int
    cam_hi: int
    pos_lo: int
    pos_hi: int


@dataclass
class TileResult:
    """One tile's sparse block (rows: target samples, cols: candidates, int32; data float32)
    and its counts. ``rows`` etc. are None when the block went to a shard file."""

    tile: Tile
    rows: np.ndarray | None
    cols: np.ndarray | None
    data: np.ndarray | None
    nnz: int
    survived: int
    segments: int
    occlusion_seconds: float
    undecided: int = 0
    occlusion_cpu_seconds: float = 0.0
    kernel_cpu_seconds: float = 0.0
    tile_cpu_seconds: float = 0.0

    @property
    def nbytes(self) -> int:
        """Bytes of the block as it travels: rows, data, and cols as one count per candidate
        (see :meth:`__getstate__`)."""
        if self.rows is None:
            return 0
        data = 0 if self.data is None else self.data.nbytes
        return self.rows.nbytes + data + 4 * (self.tile.cam_hi - self.tile.cam_lo)

    def __getstate__(self) -> dict:
        """The block's columns are sorted (by candidate), so they travel as one int32 count per
        candidate of the tile instead of one index per nonzero."""
        state = dict(self.__dict__)
        if self.cols is not None:
            state["cols"] = np.bincount(self.cols - self.tile.cam_lo, minlength=self.tile.cam_hi
                                        - self.tile.cam_lo).astype(np.int32)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        if self.cols is not None:
            tile = self.tile
            self.cols = np.repeat(np.arange(tile.cam_lo, tile.cam_hi, dtype=np.int32), self.cols)


class BuildContext:
    """Everything a tile needs, gathered once per build.

    On threads the tiles share one context. On Dask it travels in two parts: the
    :meth:`scene` (mesh, cameras) once to every worker, and each task's :meth:`span` of the
    targets (the samples of its positions alone) with the tasks of that span, so a worker
    holds about one span of targets, not all M; :meth:`join` puts the two together there.
    Tiles are numbered globally whatever a context holds: a span's positions and samples are
    renumbered from 0, and ``position_base``/``sample_base`` say where they were.

    The occlusion backend (an Embree scene or an FCL BVH) is not pickled: each process builds
    it on first use and keeps it in a cache keyed by :attr:`key`, a hash of the mesh, backend
    and tolerance.
    """

    def __init__(self, mesh: trimesh.Trimesh, candidates: CandidateTable,
                 targets: TargetSamples, backend: str, tolerance: float, values: str) -> None:
        self.mesh, self.backend, self.tolerance, self.values = mesh, backend, tolerance, values
        self.cameras = CameraArrays.of(candidates)
        self.targets = targets
        self.centres = targets.positions
        self.offsets = targets.position_offsets.astype(np.int64)
        self.position_base = self.sample_base = 0
        self.part = "whole"  # or "scene" / "targets" / "joined": what it holds and pickles
        digest = hashlib.sha256()
        for array in (mesh.vertices, mesh.faces):
            digest.update(np.ascontiguousarray(array).tobytes())
        digest.update(f"{backend}:{tolerance!r}".encode())
        self.key = digest.hexdigest()
        self._wire: dict | None = None  # what __getstate__ sends, once computed
        self._derive_scene()
        self._derive_targets()

    def _derive_scene(self) -> None:
        """The per-candidate arrays the kernel reads that follow from the cameras."""
        cameras = self.cameras
        self.half_w = np.asarray(cameras.width, dtype=float) / 2
        self.half_h = np.asarray(cameras.height, dtype=float) / 2
        self.fx, self.fy = (np.asarray(a, dtype=float) for a in (cameras.fx, cameras.fy))
        self.d_min, self.d_max = (np.asarray(a, dtype=float) for a in (cameras.d_min,
                                                                       cameras.d_max))

    def _derive_targets(self, sent: dict | None = None) -> None:
        """The arrays the kernel reads that follow from the targets: computed here, or, for
        the per-sample ones, unpacked from what the client ``sent`` (see
        :meth:`__getstate__`)."""
        targets, sent = self.targets, sent or {}
        # The reference's own per-sample expressions, evaluated by numpy once.
        computed = {"theta_cos": lambda: np.cos(targets.theta),
                    "theta_sin": lambda: np.sin(targets.theta),
                    "view_start": lambda: targets.theta - targets.angle_of_view / 2}
        for name in _PER_SAMPLE:
            setattr(self, name, unpack(sent[name], len(self.centres)) if name in sent
                    else computed[name]())
        self.cos_limit = float(np.cos(targets.angle_of_view / 2) - 1e-12)
        self.box_lo, self.box_hi = position_boxes(self.centres)

    def scene(self) -> BuildContext:
        """The mesh and cameras of this (whole) context without its targets."""
        scene = object.__new__(BuildContext)
        scene.__dict__.update({k: self.__dict__[k] for k in _SCENE + _SCENE_DERIVED})
        scene.part, scene._wire = "scene", None
        return scene

    def span(self, pos_lo: int, pos_hi: int) -> BuildContext:
        """The targets of positions [pos_lo, pos_hi) of this (whole) context alone, without
        the scene: views of this context's arrays (the per-sample ones too, so the bits are
        the same), renumbered from 0."""
        s0, s1 = int(self.offsets[pos_lo]), int(self.offsets[pos_hi])
        t = self.targets
        part = object.__new__(BuildContext)
        part.__dict__.update({k: self.__dict__[k] for k in ("backend", "tolerance", "values",
                                                             "key", "cos_limit")})
        part.targets = TargetSamples(
            t.position[s0:s1], t.theta[s0:s1], t.beta_start[s0:s1], t.weight[s0:s1],
            t.position_index[s0:s1] - pos_lo, t.half_width, t.angle_of_view, t.min_pixels,
            t.occluder_width, t.guaranteed_occluder, t.region[s0:s1])
        part.centres = self.centres[pos_lo:pos_hi]
        part.offsets = self.offsets[pos_lo:pos_hi + 1] - s0
        for name in _PER_SAMPLE:
            setattr(part, name, getattr(self, name)[s0:s1])
        part.box_lo, part.box_hi = position_boxes(part.centres)
        part.position_base, part.sample_base = pos_lo, s0
        part.part, part._wire = "targets", None
        return part

    @staticmethod
    def join(scene: BuildContext, targets: BuildContext) -> BuildContext:
        """A context of ``scene``'s mesh and cameras and ``targets``' span (no copies)."""
        joined = object.__new__(BuildContext)
        joined.__dict__.update(targets.__dict__)
        joined.__dict__.update({k: scene.__dict__[k] for k in _SCENE + _SCENE_DERIVED})
        joined.part, joined._wire = "joined", None
        return joined

    def __getstate__(self) -> dict:
        """What travels to a worker: the mesh, cameras, centres and the target fields the
        tiles read (a :meth:`scene` only the first two, a :meth:`span` only the others),
        each per-sample field once per position when every position repeats the same values
        (see :func:`~.wire.pack`); the derived arrays are recomputed there (a span's
        per-sample ones are sent: they are its bits), and the targets' ``weight`` and
        ``region`` (which no tile reads) arrive as NaN and -1 without being sent. Computed
        once: a worker passing the context on to another (Dask replicates worker to worker)
        sends what it received, without gathering anything."""
        if self._wire is not None:
            return self._wire
        state = {k: v for k, v in self.__dict__.items() if k not in _DERIVED and k != "_wire"}
        if "targets" not in state:
            self._wire = state
            return state
        targets, offsets = self.targets, self.offsets
        per_position = np.diff(offsets)
        period = int(per_position[0]) if per_position.size and (
            per_position == per_position[0]).all() else 0
        state["offsets"] = pack(offsets, 0) if period == 0 else ("steps", period, offsets.size)
        fields = {k: v for k, v in vars(targets).items()
                  if k not in ("weight", "region", "position_index")}
        # samples sit at their position's centre (then the centres say it all) …
        if period:  # compared through a broadcast view: no (M, 3) gather
            same = bits_equal(targets.position.reshape(-1, period, 3), np.broadcast_to(
                self.centres[:, None, :], (len(self.centres), period, 3)))
        else:
            same = bits_equal(targets.position, self.centres[targets.position_index])
        fields["position"] = None if same else targets.position
        for name in ("theta", "beta_start"):  # … and repeat one pattern of orientations
            fields[name] = pack(fields[name], period)
        state["targets"] = fields
        # the per-sample derived arrays travel as this process's own pattern when it repeats
        # bit for bit (unpacking it is cheaper than the cosines), else are recomputed there
        # — except a span's, whose bits are those of a slice of the whole
        packed = {name: pack(getattr(self, name), period) for name in _PER_SAMPLE}
        state["per_sample"] = {k: v for k, v in packed.items()
                               if v[0] == "tile" or self.part != "whole"}
        self._wire = state
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update({k: v for k, v in state.items() if k != "per_sample"})
        self._wire = state
        if "cameras" in state:
            self._derive_scene()
        if "targets" not in state:
            return
        fields = dict(state["targets"])
        self.offsets = unpack(state["offsets"])
        n_positions = self.offsets.size - 1
        # position_index follows from the offsets (the samples are sorted by position)
        index = np.repeat(np.arange(n_positions, dtype=np.int64), np.diff(self.offsets))
        m = index.size
        for name in ("theta", "beta_start"):
            fields[name] = unpack(fields[name], n_positions)
        if fields["position"] is None:  # each centre once per sample (a copy, not a gather)
            fields["position"] = np.repeat(self.centres, np.diff(self.offsets), axis=0)
        self.targets = TargetSamples(**fields, position_index=index,
                                     weight=np.broadcast_to(np.nan, m),
                                     region=np.broadcast_to(np.int64(-1), m))
        self._derive_targets(state.get("per_sample"))

    def occlusion(self) -> OcclusionBackend:
        """This process's backend for the context's mesh (built once, then cached)."""
        with _CACHE_LOCK:
            if self.key not in _BACKEND_CACHE:
                _BACKEND_CACHE[self.key] = make_backend(self.backend, self.mesh, self.tolerance)
            return _BACKEND_CACHE[self.key]


#: What a :meth:`BuildContext.scene` holds, and the per-candidate arrays derived from it.
_SCENE = ("mesh", "cameras", "backend", "tolerance", "values", "key")
_SCENE_DERIVED = ("half_w", "half_h", "fx", "fy", "d_min", "d_max")
#: The derived arrays of one entry per target sample (see :meth:`BuildContext._derive_targets`).
_PER_SAMPLE = ("theta_cos", "theta_sin", "view_start")
_DERIVED = (*_SCENE_DERIVED, *_PER_SAMPLE, "cos_limit", "box_lo", "box_hi")
_BACKEND_CACHE: dict[str, OcclusionBackend] = {}
_CACHE_LOCK = threading.Lock()


def _spans(offsets: np.ndarray, samples: int) -> list[tuple[int, int]]:
    """Consecutive position ranges of about ``samples`` target samples each (one range when
    all fit)."""
    n_positions, m = len(offsets) - 1, int(offsets[-1])
    if m <= samples:
        return [(0, n_positions)]
    cuts = np.unique(np.searchsorted(offsets, np.arange(0, m, samples), side="right") - 1)
    edges = np.append(cuts, n_positions)
    return list(zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True))


def plan_tiles(n_candidates: int, offsets: np.ndarray, tile_pairs: int = DEFAULT_TILE_PAIRS,
               candidates_per_tile: int | None = None) -> list[Tile]:
    """Tiles of about ``tile_pairs`` pairs covering every candidate × position.

    All positions share one tile column while the targets fit in ``tile_pairs``; beyond, one
    candidate per tile and the positions split into blocks of about ``tile_pairs`` samples.
    ``candidates_per_tile`` overrides the candidate block size."""
    n_positions = len(offsets) - 1
    m = int(offsets[-1]) if n_positions else 0
    if n_candidates == 0 or m == 0:
        return []
    if candidates_per_tile is not None or m <= tile_pairs:
        block = candidates_per_tile or max(1, tile_pairs // m)
        spans = [(0, n_positions)]
    else:
        block, spans = 1, _spans(offsets, tile_pairs)
    return [Tile(c, min(c + block, n_candidates), p0, p1)
            for c in range(0, n_candidates, block) for p0, p1 in spans]


def estimate_work(context: BuildContext,
                  workers: int = 1) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """(work (N, S), spans): each candidate's estimated cheap-test work (target samples
    tested, see :func:`~.kernels.candidate_work`) over each position span of about
    :data:`SPAN_SAMPLES` samples, from about :data:`WORK_GROUPS` groups of positions; the
    positions of a group beyond a candidate's depth of field are what the kernel skips.
    ``workers`` > 1: the candidates are split over as many threads (the same numbers)."""
    offsets, centres = context.offsets, context.centres
    spans = _spans(offsets, SPAN_SAMPLES)
    size = max(BOX, -(-len(centres) // WORK_GROUPS))
    starts = np.concatenate([np.arange(p0, p1, size) for p0, p1 in spans])
    per_position = np.diff(offsets).astype(float)
    span_of = np.searchsorted([p0 for p0, _ in spans], starts, side="right") - 1
    overhead = np.array([(p1 - p0) / BOX + 1.0 for p0, p1 in spans])
    groups = (np.minimum.reduceat(centres, starts, axis=0),
              np.maximum.reduceat(centres, starts, axis=0),
              np.add.reduceat(per_position, starts), span_of, overhead)
    position, d_max = context.cameras.position, context.d_max

    def rows(lo: int, hi: int) -> np.ndarray:
        return candidate_work(position[lo:hi], d_max[lo:hi], *groups)

    workers = max(1, min(workers, len(position) // ESTIMATE_CANDIDATES))
    if workers == 1:
        return rows(0, len(position)), spans
    edges = np.linspace(0, len(position), workers + 1).astype(np.int64).tolist()
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="camplan-plan") as pool:
        return np.concatenate(list(pool.map(rows, edges[:-1], edges[1:]))), spans


def plan_by_work(work: np.ndarray, spans: list[tuple[int, int]], per_tile: float) -> list[Tile]:
    """Tiles of consecutive candidates in each span, cut where their summed ``work``
    (from :func:`estimate_work`) reaches ``per_tile`` (a candidate above it is a tile)."""
    tiles = []
    n = work.shape[0]
    for s, (p0, p1) in enumerate(spans):
        total = np.cumsum(work[:, s])
        cuts = np.searchsorted(total, np.arange(per_tile, total[-1], per_tile), side="left")
        edges = np.unique(np.concatenate([[0], np.minimum(cuts + 1, n), [n]]))
        tiles += [Tile(a, b, p0, p1) for a, b in itertools.pairwise(edges.tolist())]
    return tiles


def _judge_unsure(context: BuildContext, cam: np.ndarray, tgt: np.ndarray) -> np.ndarray:
    """(K,) bool: the reference conditions for pairs the kernel left undecided."""
    targets = context.targets
    centre = context.centres[targets.position_index[tgt]]
    with np.errstate(invalid="ignore", divide="ignore"):  # as in the reference builder
        ok, _ = orientation_stage(context.cameras, targets, cam, tgt)
        return position_stage(context.cameras, cam, centre) & ok


#: Initial entries of each per-thread scratch buffer of the cheap tests (doubled when one
#: candidate's survivors do not fit).
SCRATCH_ENTRIES = 1 << 20
_SCRATCH = threading.local()


def _scratch(grow: bool = False) -> tuple[np.ndarray, ...]:
    """This thread's six int32 buffers (segments: cam, pos; survivors: sample, segment;
    undecided: cam, sample), reused from tile to tile so no tile maps fresh pages."""
    buffers = getattr(_SCRATCH, "buffers", None)
    if buffers is None or grow:
        size = SCRATCH_ENTRIES if buffers is None else 2 * buffers[0].size
        buffers = tuple(np.empty(size, np.int32) for _ in range(6))
        _SCRATCH.buffers = buffers
    return buffers


def _scratch_pairs(size: int) -> tuple[np.ndarray, np.ndarray]:
    """This thread's two int32 buffers of at least ``size`` entries for a part's visible
    (row, col) pairs before they are copied out."""
    pairs = getattr(_SCRATCH, "pairs", None)
    if pairs is None or pairs[0].size < size:
        pairs = tuple(np.empty(max(size, SCRATCH_ENTRIES), np.int32) for _ in range(2))
        _SCRATCH.pairs = pairs
    return pairs


def run_tile(context: BuildContext, tile: Tile) -> TileResult:
    """The visible pairs of one tile (see the module docstring), in global numbering also
    when ``context`` holds only the tile's span of the targets (:meth:`BuildContext.span`)."""
    tile_started = time.thread_time()
    cams, targets = context.cameras, context.targets
    pos_lo, pos_hi = tile.pos_lo - context.position_base, tile.pos_hi - context.position_base
    if not 0 <= pos_lo <= pos_hi <= len(context.centres):
        raise ValueError(f"{tile} is outside the context's positions")
    # survived, segments, occlusion s, undecided, occlusion CPU s, kernel CPU s
    parts, counts = [], np.zeros(6)
    c, grow = tile.cam_lo, False
    while c < tile.cam_hi:
        buffers = _scratch(grow)
        kernel_started = time.thread_time()
        n_seg, n_sample, n_unsure, reached = cheap_tests_tile(
            c, tile.cam_hi, pos_lo, pos_hi, cams.position, cams.forward,
            cams.right, cams.up, context.fx, context.fy, context.half_w, context.half_h,
            context.d_min, context.d_max, context.centres, context.offsets, targets.position,
            context.theta_cos, context.theta_sin, context.view_start, targets.beta_start,
            context.cos_limit, float(targets.occluder_width), bool(targets.mutual_occlusion),
            float(targets.half_width), float(targets.min_pixels), context.box_lo,
            context.box_hi, *buffers)
        counts[5] += time.thread_time() - kernel_started
        grow = reached == c  # not even one candidate's survivors fit
        if reached > c:
            parts.append(_visible(context, buffers, n_seg, n_sample, n_unsure, counts))
            c = reached
    rows = parts[0][0] if len(parts) == 1 else np.concatenate([p[0] for p in parts])
    cols = parts[0][1] if len(parts) == 1 else np.concatenate([p[1] for p in parts])
    data = None
    if context.values == "density":
        length = projected_length_with_axes(
            targets.position[rows], targets.theta[rows], targets.half_width,
            cams.position[cols], cams.forward[cols], cams.right[cols], cams.up[cols],
            cams.fx[cols], cams.fy[cols])
        data = pixel_density(length, targets.half_width).astype(np.float32)
    if context.sample_base:  # rows are fresh arrays (copied out of the scratch)
        rows += np.int32(context.sample_base)
    return TileResult(tile, rows, cols, data, int(rows.size), int(counts[0]), int(counts[1]),
                      float(counts[2]), int(counts[3]), float(counts[4]), float(counts[5]),
                      time.thread_time() - tile_started)


def _visible(context: BuildContext, buffers: tuple[np.ndarray, ...], n_seg: int,
             n_sample: int, n_unsure: int, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the survivors in ``buffers`` whose segment is clear, sorted by
    (candidate, target sample); adds survived, segments, occlusion seconds, undecided and
    occlusion CPU seconds to ``counts``."""
    seg_cam, seg_pos, sample, sample_seg, unsure_cam, unsure_sample = buffers
    seg_cam, seg_pos = seg_cam[:n_seg], seg_pos[:n_seg]
    sample, sample_seg = sample[:n_sample], sample_seg[:n_sample]
    if n_unsure:
        seg_cam, seg_pos, sample, sample_seg = _add_unsure(
            context, seg_cam, seg_pos, sample, sample_seg,
            unsure_cam[:n_unsure].astype(np.int64), unsure_sample[:n_unsure].astype(np.int64))
    started, cpu_started = time.perf_counter(), time.thread_time()
    blocked = context.occlusion().blocked_between(context.cameras.position, seg_cam,
                                                  context.centres, seg_pos)
    counts[2] += time.perf_counter() - started
    counts[4] += time.thread_time() - cpu_started
    rows, cols = _scratch_pairs(sample.size)
    # the kernel's survivors, then the accepted undecided pairs: each run is sorted by
    # (candidate, target sample), so one merge restores the kernel's order
    n_decided = visible_pairs(sample[:n_sample], sample_seg[:n_sample], seg_cam, blocked,
                              rows, cols)
    n_more = visible_pairs(sample[n_sample:], sample_seg[n_sample:], seg_cam, blocked,
                           rows[n_decided:], cols[n_decided:])
    if n_more:
        merged_rows, merged_cols = np.empty(n_decided + n_more, np.int32), \
            np.empty(n_decided + n_more, np.int32)
        merge_runs(rows, cols, n_decided, n_decided + n_more, merged_rows, merged_cols)
        rows, cols = merged_rows, merged_cols
    else:  # exact-size copies: the scratch is reused by the next tile
        rows, cols = rows[:n_decided].copy(), cols[:n_decided].copy()
    counts[0] += sample.size
    counts[1] += seg_cam.size
    counts[3] += n_unsure
    return rows, cols


def _add_unsure(context: BuildContext, seg_cam, seg_pos, sample, sample_seg,
                cam_u: np.ndarray, tgt_u: np.ndarray):
    """Append the undecided pairs the reference accepts, with a segment for each new
    (candidate, position)."""
    keep = _judge_unsure(context, cam_u, tgt_u)
    cam_u, tgt_u = cam_u[keep], tgt_u[keep]
    n_positions = len(context.centres)
    wanted = cam_u * n_positions + context.targets.position_index[tgt_u]
    keys = seg_cam.astype(np.int64) * n_positions + seg_pos  # ascending: the kernel's order
    at = np.searchsorted(keys, wanted)
    found = at < keys.size
    found[found] = keys[at[found]] == wanted[found]
    new = np.unique(wanted[~found])
    seg_u = np.where(found, at, keys.size + np.searchsorted(new, wanted))
    return (np.concatenate([seg_cam, (new // n_positions).astype(np.int32)]),
            np.concatenate([seg_pos, (new % n_positions).astype(np.int32)]),
            np.concatenate([sample, tgt_u.astype(np.int32)]),
            np.concatenate([sample_seg, seg_u.astype(np.int32)]))
