"""Assemble the tiles' sparse blocks into the canonical CSR of the visibility matrix.

A block (rows: target samples, cols: candidates, int32; data float32 or None for binary) is
sorted by (candidate, target sample), and blocks are taken in candidate order, so writing
every row's entries in that order leaves the row's columns sorted: O(nnz), no sort.

Writing a column-major block into a row-major CSR scatters: each entry lands in its row's
next slot, and with 10⁸ nonzeros those slots lie far apart (a cache and TLB miss per entry,
~40 ns here). So the rows are filled in windows of about :data:`WINDOW_NONZEROS` entries:
each block keeps, per candidate, a pointer to its next entry (the entries of one candidate
are sorted by row), and a window writes only the entries whose row lies in it — every entry
is read once, and the writes of a window stay within a few MB.
"""

from __future__ import annotations

from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import scipy.sparse as sp
from numba import njit

#: Fewest nonzeros per assembly thread (below, threads cost more than they save).
ASSEMBLY_NONZEROS = 1 << 20
#: Nonzeros per window of rows (2 MB of int32 indices): the writes of one window stay in cache.
WINDOW_NONZEROS = 1 << 19
#: Most (window × block) kernel calls per thread: fewer, larger windows beyond.
MAX_CALLS = 200_000


@njit(nogil=True, cache=True)
def _count_rows(rows, counts):
    """Add each block row's entries to ``counts`` (M,) in place."""
    for e in range(rows.size):
        counts[rows[e]] += 1


@njit(nogil=True, cache=True)
def _seek(rows, segments, row_lo, pointer):
    """``pointer[k]``: the first entry of candidate k's run ``segments[k]:segments[k + 1]``
    (sorted by row) whose row is at least ``row_lo``."""
    for k in range(segments.size - 1):
        lo, hi = segments[k], segments[k + 1]
        while lo < hi:
            middle = (lo + hi) // 2
            if rows[middle] < row_lo:
                lo = middle + 1
            else:
                hi = middle
        pointer[k] = lo


@njit(nogil=True, cache=True)
def _scatter_window(rows, cols, data, segments, pointer, cursor, indices, values, row_hi):
    """Place each candidate's entries from ``pointer[k]`` on whose row is below ``row_hi``
    into the CSR arrays (``cursor`` (M,): each row's next slot) and advance the pointers. An
    empty ``data`` leaves ``values`` alone (binary blocks: already 1)."""
    with_values = data.size > 0
    for k in range(segments.size - 1):
        e, end = pointer[k], segments[k + 1]
        while e < end and rows[e] < row_hi:
            row = rows[e]
            slot = cursor[row]
            indices[slot] = cols[e]
            if with_values:
                values[slot] = data[e]
            cursor[row] = slot + 1
            e += 1
        pointer[k] = e


class Assembly:
    """The CSR of blocks handed in one at a time (:meth:`add`, as the tiles finish), so the
    per-block work — counting each row's entries, locating each candidate's run — overlaps
    the tiles still running; :meth:`csr` then allocates and fills the CSR."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.shape = shape
        #: counts[1 + i]: entries of row i so far (int64, (M + 1,); the prefix sum in place
        #: gives the row pointers, and then serves the fill as each row's next slot)
        self.counts = np.zeros(shape[0] + 1, dtype=np.int64)
        self.blocks: list[Any] = []
        self.segments: list[np.ndarray] = []

    def add(self, result: Any) -> None:
        """Count one block (a :class:`~.tiles.TileResult`) in; it is kept until :meth:`csr`."""
        _count_rows(result.rows, self.counts[1:])
        self.blocks.append(result)
        # the block's runs of one candidate: entries segments[k]:segments[k + 1]
        self.segments.append(np.searchsorted(result.cols, np.arange(result.tile.cam_lo,
                                                                    result.tile.cam_hi + 1)))

    def csr(self, workers: int = 1) -> sp.csr_matrix:
        """The canonical CSR (sorted indices, float32; binary blocks are 1) of the blocks
        added; call it once (the counts become the row pointers). With ``workers`` > 1 the
        fill runs on as many threads, each filling its own range of rows (of about equal
        nonzeros) window by window, after writing its share of the values. The result does
        not depend on the order of :meth:`add` calls nor on ``workers``."""
        m, n = self.shape
        order = sorted(range(len(self.blocks)),
                       key=lambda b: (self.blocks[b].tile.cam_lo, self.blocks[b].tile.pos_lo))
        results = [self.blocks[b] for b in order]
        segments = [self.segments[b] for b in order]
        cursor = np.cumsum(self.counts, out=self.counts)
        nnz = int(cursor[-1])
        index = np.int32 if max(m, n, nnz) < 2**31 - 1 else np.int64
        indptr = cursor.astype(index)
        cursor = cursor[:-1]  # row i's next slot, from indptr[i] on
        indices = np.empty(nnz, dtype=index)
        values = np.empty(nnz, dtype=np.float32)
        binary = all(r.data is None for r in results)
        if not binary:
            values[:] = 1  # the binary blocks among them keep these
        empty = np.zeros(0, np.float32)
        workers = max(1, min(workers, nnz // ASSEMBLY_NONZEROS))
        windows = max(1, min(-(-nnz // (WINDOW_NONZEROS * workers)),
                             MAX_CALLS // max(len(results), 1)))

        def fill(row_lo: int, row_hi: int) -> None:
            if binary:  # first touch of this thread's share of the values, here
                values[indptr[row_lo]:indptr[row_hi]] = 1
            pointers = []
            for r, segment in zip(results, segments, strict=True):
                pointer = np.empty(segment.size - 1, np.int64)
                _seek(r.rows, segment, row_lo, pointer)
                pointers.append(pointer)
            ends = np.searchsorted(indptr, np.linspace(indptr[row_lo], indptr[row_hi],
                                                       windows + 1)[1:-1])
            for window_hi in [*np.clip(ends, row_lo, row_hi).tolist(), row_hi]:
                for r, segment, pointer in zip(results, segments, pointers, strict=True):
                    _scatter_window(r.rows, r.cols, empty if r.data is None else r.data,
                                    segment, pointer, cursor, indices, values, window_hi)

        if workers == 1:
            fill(0, m)
        else:
            edges = np.searchsorted(indptr, np.linspace(0, nnz, workers + 1)[1:-1])
            edges = [0, *edges.tolist(), m]
            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(fill, edges[:-1], edges[1:]))
        matrix = sp.csr_matrix((values, indices, indptr), shape=self.shape)
        matrix.has_sorted_indices = True
        return matrix


def assemble(results: Iterable[Any], shape: tuple[int, int], workers: int = 1) -> sp.csr_matrix:
    """The canonical CSR of the tiles' blocks (:class:`~.tiles.TileResult`: ``tile``,
    ``rows``, ``cols``, ``data``), as :meth:`Assembly.csr` fills it."""
    assembly = Assembly(shape)
    for result in results:
        assembly.add(result)
    return assembly.csr(workers)
