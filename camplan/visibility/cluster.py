"""Dask: a client from the CLI's options, and visibility tiles as tasks on its cluster.

camplan grows no scheduler of its own: a ``dask.distributed.Client`` — of a ``LocalCluster``,
an existing scheduler, dask-jobqueue or the Dask Kubernetes operator — runs the same tiles a
thread pool would. The :class:`~.tiles.BuildContext` (mesh, candidates, targets) is scattered
to every worker once; each worker builds its occlusion backend once (a cache keyed by the
context's hash) and returns sparse blocks, or writes them as shards.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from camplan import interrupt
from camplan.visibility.tiles import BuildContext, Tile, TileResult, run_tile


@contextmanager
def client_from_options(workers: int | None = None, scheduler: str | None = None,
                        memory_limit: str | None = None) -> Iterator[Any | None]:
    """Yield a Dask client for ``--workers N`` (a LocalCluster of N single-threaded worker
    processes) or ``--scheduler ADDRESS`` (an existing cluster), or None when neither is
    given; close what was opened on exit. ``memory_limit`` (e.g. ``"1GB"``) is per worker.
    The LocalCluster's workers run without Dask's statistical profiler (its dashboard page
    stays empty); an existing cluster keeps its own configuration.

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

    # the workers' statistical profiler (a stack sample every 10 ms, for the dashboard's
    # profile page) costs each worker about 2 % of a core, idle or busy, here
    with dask.config.set({"distributed.worker.profile.enabled": False}):  # given to the nannies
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


def _remote_tile(tile: Tile, index: int, context: BuildContext,
                 directory: str | None) -> TileResult:
    if directory is None:
        return run_tile(context, tile)
    from camplan.visibility.shards import write_tile

    return write_tile(context, Path(directory), index, tile)


def broadcast(client: Any, context: BuildContext) -> Future:
    """Start scattering ``context`` to every worker of ``client``'s cluster (once per
    worker) on a background thread, so the caller can plan the tiles meanwhile; the
    returned future gives the Dask future of the scattered context."""
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="camplan-broadcast")
    try:
        return pool.submit(client.scatter, context, broadcast=True, hash=False)
    finally:
        pool.shutdown(wait=False)  # the thread ends with the scatter


def run_on_client(client: Any, context: BuildContext, tiles: list[Tile],
                  directory: Path | None = None,
                  order: Sequence[int] | None = None,
                  shared: Future | None = None) -> Iterator[TileResult]:
    """Tiles as tasks on ``client``'s cluster, submitted in ``order`` (indices into
    ``tiles``; Dask starts tasks of one submission first come, first served), results as
    they complete (any order: the assembly does not depend on it). ``shared``: the
    context's :func:`broadcast`, if already started. Shard files are numbered by the tile's
    index in ``tiles``. A stop request cancels the tasks not yet done."""
    from dask.distributed import as_completed

    shared = (broadcast(client, context) if shared is None else shared).result()
    if not tiles:
        client.cancel(shared)
        return
    order = list(range(len(tiles))) if order is None else [int(i) for i in order]
    futures = client.map(_remote_tile, [tiles[i] for i in order], order, context=shared,
                         directory=None if directory is None else str(directory), pure=False)
    try:  # results gathered in the background as tasks finish, not one round trip each
        for future, result in as_completed(futures, with_results=True):
            interrupt.check()
            future.release()
            yield result
    finally:
        client.cancel(futures)
        client.cancel(shared)
