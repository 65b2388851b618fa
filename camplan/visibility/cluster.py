"""Dask: a client from the CLI's options, and visibility tiles as tasks on its cluster.

camplan grows no scheduler of its own: a ``dask.distributed.Client`` — of a ``LocalCluster``,
an existing scheduler, dask-jobqueue or the Dask Kubernetes operator — runs the same tiles a
thread pool would. The :class:`~.tiles.BuildContext`'s scene (mesh, candidates) is scattered
to every worker once, each task's span of the targets with the task; each worker builds its
occlusion backend once (a cache keyed by the context's hash) and returns sparse blocks, or
writes them as shards.
"""

from __future__ import annotations

import itertools
import pickle
from collections import Counter
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from camplan import interrupt
from camplan.visibility.matrix import BuildStats
from camplan.visibility.tiles import BuildContext, Tile, TileResult, run_tile

#: Environment variables the LocalCluster's workers do not get from Dask (None: not set, so a
#: worker has the caller's). Dask starts workers with MALLOC_TRIM_THRESHOLD_=65536, to hand
#: freed memory back to the system at once; but any explicit threshold turns off glibc's
#: adaptive mmap threshold, so every array above 128 KiB is mapped afresh and page-faulted
#: in: on the 20×20 district about 100 k faults and 0.2–0.3 s of system time per worker and
#: build, ~5 % of the wall time. Left to adapt: ~12 k faults, ~10 MB more peak per worker.
WORKER_ENVIRONMENT_UNSET = ("MALLOC_TRIM_THRESHOLD_",)


@contextmanager
def client_from_options(workers: int | None = None, scheduler: str | None = None,
                        memory_limit: str | None = None) -> Iterator[Any | None]:
    """Yield a Dask client for ``--workers N`` (a LocalCluster of N single-threaded worker
    processes) or ``--scheduler ADDRESS`` (an existing cluster), or None when neither is
    given; close what was opened on exit. ``memory_limit`` (e.g. ``"1GB"``) is per worker.
    The LocalCluster's workers run without Dask's statistical profiler (its dashboard page
    stays empty) and without Dask's values of :data:`WORKER_ENVIRONMENT_UNSET`; an existing
    cluster keeps its own configuration.

    Raises ``ValueError`` for both options at once or a worker count below 1."""
    if workers is not None and scheduler is not None:
        raise ValueError("give --workers or --scheduler, not both")
    if workers is None and scheduler is None:
        yield None
        return
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        _probe_tcp(scheduler)
        with Client(scheduler, timeout="5s") as client:
            yield client
        return
    if int(workers) < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    import dask

    # The workers' statistical profiler (a stack sample every 10 ms, for the dashboard's
    # profile page) costs each worker about 2 % of a core, idle or busy, here.
    with dask.config.set({"distributed.worker.profile.enabled": False,  # given to the nannies
                          **{f"distributed.nanny.pre-spawn-environ.{name}": None
                             for name in WORKER_ENVIRONMENT_UNSET}}):
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                               memory_limit=memory_limit or "auto", dashboard_address=":0")
    with cluster, Client(cluster) as client:
        yield client


def _probe_tcp(address: str, timeout: float = 5.0) -> None:
    """Raise ``OSError`` at once when a ``tcp://host:port`` scheduler refuses connections
    (Dask's client would retry until its timeout); other schemes are left to Dask."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp" or parts.port is None:
        return
    with socket.create_connection((parts.hostname or "127.0.0.1", parts.port), timeout):
        pass


def _remote_tile(tile: Tile, index: int, scene: BuildContext, targets: BuildContext,
                 directory: str | None) -> TileResult:
    context = BuildContext.join(scene, targets)
    if directory is None:
        return run_tile(context, tile)
    from camplan.visibility.shards import write_tile

    return write_tile(context, Path(directory), index, tile)


def broadcast(client: Any, context: BuildContext) -> Future:
    """Start scattering the :meth:`~.tiles.BuildContext.scene` of ``context`` (mesh,
    cameras) to every worker of ``client``'s cluster (once per worker) on a background
    thread, so the caller can plan the tiles meanwhile; the returned future gives the Dask
    future of the scattered scene."""
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="camplan-broadcast")
    try:
        return pool.submit(client.scatter, context.scene(), broadcast=True, hash=False)
    finally:
        pool.shutdown(wait=False)  # the thread ends with the scatter


#: Tasks each worker has been handed and not yet returned: one running, one waiting, so no
#: worker idles while the client hears of a finished task and submits the next.
IN_FLIGHT_PER_WORKER = 2


def run_on_client(client: Any, context: BuildContext, tiles: list[Tile],
                  directory: Path | None = None,
                  order: Sequence[int] | None = None,
                  shared: Future | None = None,
                  stats: BuildStats | None = None) -> Iterator[TileResult]:
    """Tiles as tasks on ``client``'s cluster, submitted in ``order`` (indices into
    ``tiles``), results as they complete (any order: the assembly does not depend on it).

    ``shared``: the context's :func:`broadcast`, if already started. Each span of positions
    (a tile column) is scattered as the context's :meth:`~.tiles.BuildContext.span` when its
    first task is submitted and released when its last task is done, and only
    :data:`IN_FLIGHT_PER_WORKER` tasks per worker are out at once (Dask fetches a task's
    data when the task is assigned): with ``order`` span by span, a worker holds the targets
    of about one span, not all of them. Shard files are numbered by the tile's index in
    ``tiles``. ``stats.bytes_sent`` (if given) counts the pickled bytes the client sends: the
    scene once per worker, each span once. A stop request cancels the tasks not yet done."""
    from dask.distributed import as_completed

    scene = (broadcast(client, context) if shared is None else shared).result()
    if not tiles:
        client.cancel(scene)
        return
    order = list(range(len(tiles))) if order is None else [int(i) for i in order]
    left = Counter((tiles[i].pos_lo, tiles[i].pos_hi) for i in order)  # tasks per span
    spans: dict[tuple[int, int], Any] = {}  # span → its scattered targets
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    waiting, running = iter(order), as_completed(with_results=True)
    if stats is not None:
        stats.bytes_sent += workers * len(pickle.dumps(context.scene()))
    target = None if directory is None else str(directory)

    def submit(count: int) -> None:
        for i in itertools.islice(waiting, count):
            span = (tiles[i].pos_lo, tiles[i].pos_hi)
            if span not in spans:
                part = context.span(*span)
                if stats is not None:
                    stats.bytes_sent += len(pickle.dumps(part))
                spans[span] = client.scatter(part, hash=False)
            running.add(client.submit(_remote_tile, tiles[i], i, scene, spans[span], target,
                                      pure=False))

    submit(IN_FLIGHT_PER_WORKER * workers)
    try:  # results gathered in the background as tasks finish, not one round trip each
        for future, result in running:
            interrupt.check()
            future.release()
            span = (result.tile.pos_lo, result.tile.pos_hi)
            left[span] -= 1
            if left[span] == 0:
                client.cancel(spans.pop(span))
            submit(1)
            yield result
    finally:
        client.cancel(list(running.futures) + list(spans.values()) + [scene])
