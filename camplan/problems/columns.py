"""Coverage matrices kept out of core: a `ColumnSource` yields the (M, N) matrix A block by block.

A `Problem` whose ``matrix`` is a `ColumnSource` never holds A in memory: its evaluation
(`Problem.coverage_counts`, the objective, feasibility), its reachability check
(`reachability.max_coverage`) and the solvers that take the feature ``out_of_core`` (greedy
for FIX and MIN, stochastic-greedy and randgreedi for FIX, auto by running greedy) read one
block at a time, so memory is O(nnz of one block) + O(N + M) (plus `ShardColumns`' bounded
cache).

A source is a list of blocks, each covering the candidates [cam_lo, cam_hi) × some target
rows; every non-zero of A lies in exactly one block, and a block holds its entries sorted by
(candidate, target row). The blocks tile A: two blocks' candidate ranges are equal or
disjoint, and blocks sharing a range hold disjoint target rows (a grid of candidate ×
target tiles). Blocks come in order of (cam_lo, first row), so the entries of one column
are met in increasing row order — the order of the in-memory CSC, which makes sums over a
column bit for bit the same as in memory.

`CsrColumns` cuts an in-memory matrix into such blocks (an in-memory matrix read through
the streamed code paths: the tests' out-of-core leg, `reachability.max_coverage`);
`RowSubset` keeps some target rows of a source (`Problem.select_targets`, so
`Problem.drop_unreachable` works out of core).

`ShardColumns` is the source of a sharded visibility matrix (duck-typed: ``shape``,
``manifest["shards"]`` with ``cam_lo``/``cam_hi``/``nnz`` and ``read_shard(i)`` → rows, cols,
data-or-None), with the same value rule as an in-memory problem: 1 where visible (and pixel
density ≥ ``min_density`` when given).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

__all__ = ["Block", "ColumnSource", "CsrColumns", "RowSubset", "ShardColumns"]


class Block(NamedTuple):
    """One block of A: candidates [``cam_lo``, ``cam_hi``); ``rows`` (nnz,) int32 target rows,
    ``cols`` (nnz,) int32 candidates, ``vals`` (nnz,) float64 in (0, 1], sorted by (col, row)."""

    cam_lo: int
    cam_hi: int
    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray

    def column_ptr(self) -> np.ndarray:
        """(cam_hi − cam_lo + 1,) int64: the entries of candidate cam_lo + i are
        ``ptr[i]:ptr[i + 1]`` (CSC pointers local to the block)."""
        return np.searchsorted(self.cols, np.arange(self.cam_lo, self.cam_hi + 1)).astype(
            np.int64)


class ColumnSource:
    """An (M targets × N candidates) coverage matrix read block by block (module docstring).

    Subclasses set ``shape``, ``cam_ranges`` ((K, 2) int64 [cam_lo, cam_hi) of every block)
    and implement `read` (block i) and ``fractional`` (whether any entry is below 1)."""

    shape: tuple[int, int]
    cam_ranges: np.ndarray
    fractional: bool = False

    def read(self, index: int) -> Block:
        raise NotImplementedError

    @property
    def nnz(self) -> int:
        return int(sum(self.read(i).rows.size for i in range(len(self.cam_ranges))))

    def blocks(self, candidates: np.ndarray | None = None) -> Iterator[Block]:
        """The blocks holding any of ``candidates`` ((N,) bool mask; None: all), in order."""
        if candidates is None:
            wanted = range(len(self.cam_ranges))
        else:
            # A block is wanted when its candidate range holds a True entry of the mask.
            seen = np.concatenate([[0], np.cumsum(candidates, dtype=np.int64)])
            lo, hi = self.cam_ranges[:, 0], self.cam_ranges[:, 1]
            wanted = np.flatnonzero(seen[hi] > seen[lo]).tolist()
        for index in wanted:
            yield self.read(index)

    def __matmul__(self, vector: Any) -> np.ndarray:
        """A @ vector for an (N,) vector, streamed: (M,) float64."""
        vector = np.asarray(vector, dtype=np.float64)
        if vector.shape != (self.shape[1],):
            raise ValueError(f"expected a vector of shape ({self.shape[1]},)")
        out = np.zeros(self.shape[0])
        for block in self.blocks(vector != 0):
            out += np.bincount(block.rows, weights=block.vals * vector[block.cols],
                               minlength=self.shape[0])
        return out

    def select_rows(self, rows: Any) -> ColumnSource:
        """The source of A[rows] for increasing target ``rows`` (so that every column keeps
        its row order), read through this one (`RowSubset`)."""
        return RowSubset(self, rows)

    def row_counts(self) -> np.ndarray:
        """(M,) int64: the non-zeros of each target row (how many candidates see it), streamed."""
        counts = np.zeros(self.shape[0], dtype=np.int64)
        for block in self.blocks():
            counts += np.bincount(block.rows, minlength=self.shape[0])
        return counts

    def __repr__(self) -> str:
        return f"{type(self).__name__}(shape={self.shape}, blocks={len(self.cam_ranges)})"


class CsrColumns(ColumnSource):
    """An in-memory (M, N) matrix as blocks of ``width`` candidates × ``row_blocks`` equal
    ranges of target rows (module docstring); entries as stored (in (0, 1]), zeros dropped."""

    def __init__(self, matrix: Any, width: int | None = None, row_blocks: int = 1) -> None:
        csc = sp.csc_matrix(matrix, dtype=np.float64)
        csc.eliminate_zeros()
        csc.sort_indices()
        self.csc = csc
        self.shape = tuple(int(v) for v in csc.shape)
        n_targets, n_candidates = self.shape
        width = max(1, int(width or n_candidates or 1))
        starts = np.arange(0, n_candidates, width, dtype=np.int64)
        ranges = np.stack([starts, np.minimum(starts + width, n_candidates)], axis=1)
        self.row_edges = np.linspace(0, n_targets, max(1, int(row_blocks)) + 1).astype(np.int64)
        n_rows = self.row_edges.size - 1
        self.cam_ranges = np.repeat(ranges, n_rows, axis=0).reshape(-1, 2)
        self.fractional = bool(csc.nnz and np.any(csc.data < 1))

    @property
    def nnz(self) -> int:
        return int(self.csc.nnz)

    def read(self, index: int) -> Block:
        lo, hi = (int(v) for v in self.cam_ranges[index])
        part = index % (self.row_edges.size - 1)
        first, last = self.row_edges[part], self.row_edges[part + 1]
        whole = (first, last, lo, hi) == (0, self.shape[0], 0, self.shape[1])
        tile = self.csc if whole else self.csc[first:last, lo:hi].tocsc()
        tile.sort_indices()
        cols = np.repeat(np.arange(lo, hi, dtype=np.int32), np.diff(tile.indptr))
        return Block(lo, hi, (tile.indices + first).astype(np.int32), cols,
                     np.array(tile.data, np.float64))


class RowSubset(ColumnSource):
    """The rows ``rows`` (strictly increasing indices) of another source, renumbered 0, 1, …;
    memory O(M) for the renumbering."""

    def __init__(self, source: ColumnSource, rows: Any) -> None:
        rows = np.asarray(rows, dtype=np.int64).ravel()
        if rows.size and (np.any(np.diff(rows) <= 0) or rows[0] < 0
                          or rows[-1] >= source.shape[0]):
            raise ValueError(f"an out-of-core matrix selects strictly increasing rows in "
                             f"[0, {source.shape[0]})")
        self.source = source
        self.renumber = np.full(source.shape[0], -1, np.int64)
        self.renumber[rows] = np.arange(rows.size)
        self.shape = (int(rows.size), int(source.shape[1]))
        self.cam_ranges = source.cam_ranges
        self.fractional = source.fractional
        self._nnz: int | None = None

    @property
    def nnz(self) -> int:
        if self._nnz is None:  # streamed once
            self._nnz = super().nnz
        return self._nnz

    def read(self, index: int) -> Block:
        block = self.source.read(index)
        rows = self.renumber[block.rows]
        keep = rows >= 0
        return Block(block.cam_lo, block.cam_hi, rows[keep].astype(np.int32),
                     block.cols[keep], block.vals[keep])


class ShardColumns(ColumnSource):
    """The `ColumnSource` of a sharded visibility matrix (module docstring); ``min_density``
    (px/m) drops entries below it, which needs shards of pixel densities.

    ``cache_mb``: blocks read are kept, first come first kept, until they take this much
    memory (never evicted: greedy's passes scan the blocks in order, where evicting the
    oldest would keep nothing); so memory is O(cache_mb + one block) + O(N + M), and a
    matrix smaller than the cache is read from disk once. Not sent along when pickled."""

    def __init__(self, sharded: Any, min_density: float | None = None,
                 cache_mb: float = 64.0) -> None:
        self.sharded = sharded
        self.cache_bytes = int(cache_mb * 1e6)
        self._cache: dict[int, Block] = {}
        self._cached = 0
        self.shape = tuple(int(v) for v in sharded.shape)
        shards = sharded.manifest["shards"]
        self.cam_ranges = np.array([[s["cam_lo"], s["cam_hi"]] for s in shards],
                                   np.int64).reshape(-1, 2)
        # Blocks in (candidate range, first position) order: see the module docstring.
        self.order = np.lexsort(([s["pos_lo"] for s in shards], self.cam_ranges[:, 0]))
        self.cam_ranges = self.cam_ranges[self.order]
        self._nnz = None if min_density is not None else int(sum(s["nnz"] for s in shards))
        if min_density is not None and sharded.manifest.get("values") != "density":
            raise ValueError("min_density needs a matrix of pixel densities (values='density')")
        self.min_density = min_density

    @property
    def nnz(self) -> int:
        if self._nnz is None:
            self._nnz = super().nnz
        return self._nnz

    def read(self, index: int) -> Block:
        block = self._cache.get(index)
        if block is None:
            block = self._read(index)
            size = sum(a.nbytes for a in block[2:])
            if self._cached + size <= self.cache_bytes:
                self._cache[index] = block
                self._cached += size
        return block

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_cache": {}, "_cached": 0}

    def _read(self, index: int) -> Block:
        rows, cols, data = self.sharded.read_shard(int(self.order[index]))
        if data is not None:  # pixel densities: the in-memory rule of `from_visibility`
            keep = data != 0 if self.min_density is None else data >= self.min_density
            rows, cols = rows[keep], cols[keep]
        lo, hi = self.cam_ranges[index]
        return Block(int(lo), int(hi), rows, cols, np.ones(rows.size))
