"""Build the visibility matrix tile by tile: in this thread, on a thread pool, or on Dask.

The tiles of :mod:`.tiles` are independent, so the same blocks come back whichever way they
run and assemble into the same CSR (bit for bit) as a serial build. Between tiles the builder
consults :mod:`camplan.interrupt`, so Ctrl-C stops it within about one tile's time.
"""

from __future__ import annotations

import itertools
import os
import queue
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from camplan import interrupt
from camplan.cameras import CandidateTable
from camplan.environment import Environment
from camplan.progress import progress_bar
from camplan.targets import TargetSamples
from camplan.visibility.assembly import Assembly
from camplan.visibility.backends import DEFAULT_TOLERANCE, backend_name
from camplan.visibility.matrix import BuildStats, VisibilityMatrix
from camplan.visibility.shards import ShardedMatrix, write_manifest, write_tile
from camplan.visibility.tiles import (
    DEFAULT_TILE_PAIRS,
    MAX_TILES,
    BuildContext,
    Tile,
    TileResult,
    estimate_work,
    plan_by_work,
    plan_tiles,
    run_tile,
)

#: Estimated work per tile on threads (target samples tested, see
#: :func:`~.tiles.estimate_work`): 10–40 ms on one core here, so the per-tile Python work
#: (~0.1 ms) is under 1 % and a stop request is honoured within a fraction of a second.
TILE_WORK = 1 << 23
#: Estimated work per Dask task: at least 0.1 s of CPU per task on the 20 × 20 city district
#: here (``results/scale.md``; with the closed-form orientation kernel 2^27 gave 0.093 s), so
#: Dask's own few ms per task (scheduling, serialising the block) stay a few per cent.
DASK_TILE_WORK = 1 << 28
#: Smallest default tile (estimated work), when a small build is split so every worker has
#: about four tiles.
MIN_TILE_WORK = 1 << 18


def default_workers() -> int:
    """Threads used when ``workers`` is not given: every core this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
        os.cpu_count() or 1)


def _plan(context: BuildContext, n: int, m: int, workers: int, on_cluster: bool,
          tile_pairs: int | None, chunk_size: int | None) -> tuple[list[Tile], np.ndarray]:
    """The build's tiles and each one's estimated work: by estimated work (the default), or
    by pairs when ``tile_pairs`` or ``chunk_size`` is given (then the work is the pairs);
    never more than :data:`MAX_TILES` tiles."""
    if tile_pairs is not None or chunk_size is not None:
        pairs = DEFAULT_TILE_PAIRS if tile_pairs is None else tile_pairs
        tiles = plan_tiles(n, context.offsets, max(pairs, -(-n * m // MAX_TILES)), chunk_size)
        offsets = context.offsets
        return tiles, np.array([(t.cam_hi - t.cam_lo) * (offsets[t.pos_hi] - offsets[t.pos_lo])
                                for t in tiles], dtype=float)
    if n == 0 or m == 0:
        return [], np.zeros(0)
    work, spans = estimate_work(context, 1 if on_cluster else workers)
    total = float(work.sum())
    per_tile = min(DASK_TILE_WORK if on_cluster else TILE_WORK,
                   max(MIN_TILE_WORK, total / (4 * workers)))
    tiles = plan_by_work(work, spans, max(per_tile, total / MAX_TILES))
    # each tile's share: a prefix sum per span, read at the tile's candidate edges
    prefix = np.vstack([np.zeros((1, work.shape[1])), np.cumsum(work, axis=0)])
    span_of = {span: s for s, span in enumerate(spans)}
    lo, hi, column = (np.array(v, dtype=np.int64) for v in zip(
        *[(t.cam_lo, t.cam_hi, span_of[t.pos_lo, t.pos_hi]) for t in tiles], strict=True))
    return tiles, prefix[hi, column] - prefix[lo, column]


def _span_by_span(tiles: list[Tile], estimate: np.ndarray) -> np.ndarray:
    """Indices of ``tiles`` for Dask: the spans of positions one after another, largest
    estimated work first, and each span's tiles largest first (longest-processing-time
    order: the last tasks to start are the smallest, so the workers finish close together),
    so a span's targets are released from the workers before the next span's arrive."""
    spans = np.array([(t.pos_lo, t.pos_hi) for t in tiles], dtype=np.int64).reshape(-1, 2)
    _, span_of = np.unique(spans, axis=0, return_inverse=True)
    span_of = span_of.reshape(-1)
    span_work = np.bincount(span_of, weights=estimate)
    return np.lexsort((-estimate, span_of, -span_work[span_of]))


def _caller_cpu(started: float, stats: BuildStats, tiles_here: bool) -> float:
    """The calling thread's CPU seconds since ``started`` outside the tiles (``tiles_here``:
    the tiles ran in this thread too)."""
    spent = time.thread_time() - started
    return max(spent - stats.tile_cpu_seconds, 0.0) if tiles_here else spent


def _serial(run: Callable[[Tile], TileResult], tiles: list[Tile]) -> Iterator[TileResult]:
    for tile in tiles:
        interrupt.check()
        yield run(tile)


def _threaded(run: Callable[[Tile], TileResult], tiles: list[Tile],
              workers: int) -> Iterator[TileResult]:
    """Tiles on ``workers`` threads, at most 2 × workers in flight, results as they complete
    (the assembly does not depend on their order). A finished tile's successor is submitted
    before its result is handed on, so no thread waits for a slower tile ahead of it; each
    finished tile puts itself in a queue, so the calling thread's wait is one lock."""
    finished: queue.SimpleQueue[Future] = queue.SimpleQueue()
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="camplan-tile") as pool:
        ahead, pending = iter(tiles), set()

        def submit(count: int) -> None:
            for tile in itertools.islice(ahead, count):
                future = pool.submit(run, tile)
                future.add_done_callback(finished.put)
                pending.add(future)

        submit(2 * workers)
        try:
            while pending:
                future = finished.get()
                pending.discard(future)
                interrupt.check()
                submit(1)
                yield future.result()
        finally:
            for future in pending:
                future.cancel()


def visibility_matrix(
    environment: Environment,
    candidates: CandidateTable,
    targets: TargetSamples,
    backend: str = "auto",
    chunk_size: int | None = None,
    values: str = "binary",
    tolerance: float = DEFAULT_TOLERANCE,
    progress: bool | None = None,
    workers: int | None = None,
    client: Any | None = None,
    shard_dir: str | Path | None = None,
    tile_pairs: int | None = None,
) -> VisibilityMatrix | ShardedMatrix:
    """Build the visibility matrix of ``targets`` (rows) from ``candidates`` (columns).

    The work is cut into candidate × position tiles of about equal estimated work (target
    samples within reach of the candidates' depth of field: :data:`TILE_WORK` on threads,
    :data:`DASK_TILE_WORK` on Dask, smaller — down to :data:`MIN_TILE_WORK` — so each worker
    gets about four tiles; at most 10⁵ tiles), or of about ``tile_pairs`` pairs. Per tile: a
    fused kernel runs depth of field and field of view per (candidate, position), then angle
    of view, mutual occlusion and the pixel threshold per target sample; one
    environment-occlusion segment is cast per surviving (candidate, position) — orientations
    and occluder starts share the line of sight.

    Args:
        backend: ``"embree"``, ``"fcl"`` or ``"auto"`` (embree when importable).
        chunk_size: candidates per tile (tiles by pairs, ``tile_pairs`` per tile column).
        values: ``"binary"`` (1 where visible) or ``"density"`` (pixel density, px/m).
        tolerance: metres cut from both ends of each segment (see :mod:`.backends`).
        progress: show a progress bar over tiles (None: only in a terminal or notebook).
        workers: threads on this machine (default: all cores; 1 runs in this thread).
            Ignored when ``client`` is given.
        client: a ``dask.distributed.Client``: tiles become tasks on its cluster.
        shard_dir: write the matrix as shards there (see :mod:`.shards`; on a cluster, a
            directory every worker can write) and return a :class:`ShardedMatrix` instead of
            assembling the CSR in memory.
        tile_pairs: candidate × target-sample pairs per tile (instead of the work estimate).

    The result is the same matrix, bit for bit, for every ``workers``, ``client`` and tiling.
    """
    if values not in ("binary", "density"):
        raise ValueError(f"values must be 'binary' or 'density', not {values!r}")
    started, caller_started = time.perf_counter(), time.thread_time()
    context = BuildContext(environment.mesh, candidates, targets, backend_name(backend),
                           tolerance, values)
    n, m = len(candidates), len(targets)
    workers = default_workers() if workers is None else max(1, int(workers))
    shared = None
    if client is not None:
        from camplan.visibility.cluster import broadcast, run_on_client

        shared = broadcast(client, context)  # travels while the tiles are planned
        workers = max(1, len(client.scheduler_info().get("workers", {})))
    tiles, estimate = _plan(context, n, m, workers, client is not None, tile_pairs,
                            chunk_size)
    stats = BuildStats(backend=context.backend, pairs=n * m,
                       position_pairs=n * len(context.centres))
    directory = None if shard_dir is None else Path(shard_dir)
    if directory is not None:
        directory.mkdir(parents=True, exist_ok=True)
        number = {tile: i for i, tile in enumerate(tiles)}

        def run(tile: Tile) -> TileResult:
            return write_tile(context, directory, number[tile], tile)
    else:
        def run(tile: Tile) -> TileResult:
            return run_tile(context, tile)
    tiles_here = False
    if client is not None:
        results = run_on_client(client, context, tiles, directory,
                                _span_by_span(tiles, estimate), shared, stats)
        stats.workers = workers
    elif workers == 1 or len(tiles) < 2:
        results, stats.workers, tiles_here = _serial(run, tiles), 1, True
    else:
        results, stats.workers = _threaded(run, tiles, workers), workers
    assembly = Assembly((m, n))  # counts each block as it arrives, while tiles still run
    nnz: dict[Tile, int] = {}
    with progress_bar(len(tiles), "visibility", progress) as advance:
        for result in results:
            stats.survived_cheap_tests += result.survived
            stats.segments_cast += result.segments
            stats.occlusion_seconds += result.occlusion_seconds
            stats.visible += result.nnz
            stats.bytes_returned += result.nbytes
            stats.undecided += result.undecided
            stats.occlusion_cpu_seconds += result.occlusion_cpu_seconds
            stats.kernel_cpu_seconds += result.kernel_cpu_seconds
            stats.tile_cpu_seconds += result.tile_cpu_seconds
            if result.rows is not None:
                assembly.add(result)
            nnz[result.tile] = result.nnz
            stats.chunks += 1
            advance(1)
    stats.seconds = time.perf_counter() - started
    if directory is not None:
        stats.caller_cpu_seconds = _caller_cpu(caller_started, stats, tiles_here)
        return write_manifest(directory, candidates, targets, values, tiles,
                              [nnz[tile] for tile in tiles], stats)
    assembly_started = time.perf_counter()
    matrix = assembly.csr(workers if client is None else default_workers())
    stats.assembly_seconds = time.perf_counter() - assembly_started
    stats.visible = int(matrix.nnz)
    stats.seconds = time.perf_counter() - started
    stats.caller_cpu_seconds = _caller_cpu(caller_started, stats, tiles_here)
    return VisibilityMatrix(matrix, candidates, targets, stats)
