"""Greedy's surrogate gains: the kernels, and where the columns come from (in memory or out
of core) — one `Columns` interface for greedy, stochastic-greedy and randgreedi.

Surrogate (see :mod:`camplan.solvers.greedy`): F(b) = Σ_j r_j · min(c_j(b), k); the gain of
candidate i is Σ_j r_j (min(c_j + a_ji, k) − c_j) over the samples not yet covered.

- `MemoryColumns`: the problem's CSC (`CoverageModel.columns`); gains one candidate at a
  time (``width`` 1), exactly as before.
- `StreamedColumns`: an out-of-core problem's `camplan.problems.columns.ColumnSource`; every
  call reads the blocks holding the candidates asked for, one block at a time (memory O(nnz of
  one block) + O(N + M)), so callers ask for many candidates at once (``width`` > 1).

Both also add or remove a chosen column (`Columns.apply`) and give the ΔW of removing one
(`Columns.removal_delta`, greedy's MIN prune). Both sum a column's entries in row order
from 0 — a column split over blocks carries its running sum from block to block — so they
return the same floats and greedy makes the same choices from either. ``entries`` counts
the non-zeros read for gains (the work behind the evaluation counts), ``blocks_read`` the
blocks visited (streamed only; from disk or `ShardColumns`' cache).
"""

from __future__ import annotations

import functools

import numpy as np

from camplan.problems import Problem
from camplan.solvers import _coverage as cov
from camplan.solvers._counts import (
    apply_column,
    apply_column_from,
    jit,
    jit_inline,
    removal_delta_from,
)

__all__ = ["Columns", "MemoryColumns", "Stopped", "StreamedColumns", "add_surrogate_gains",
           "columns_of", "surrogate_gain", "surrogate_gains", "warm_up_kernels"]

@jit_inline
def _gain_from(gain, column, counts, row_value, k, threshold, col_ptr, col_rows, col_vals):
    """``gain`` plus Σ_j r_j (min(c_j + a_ji, k) − c_j) over the column's samples not yet
    covered, summed in row order (a column split over blocks sums to the same float)."""
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        count = counts[j]
        if count < threshold:
            after = count + col_vals[p]
            gain += row_value[j] * ((after if after < k else k) - count)
    return gain


@jit_inline
def surrogate_gain(column, counts, row_value, k, threshold, col_ptr, col_rows, col_vals):
    """The increase Σ_j r_j (min(c_j + a_ji, k) − c_j) of the submodular surrogate
    Σ_j r_j min(c_j, k) ("every sample split into k instances") when adding ``column``."""
    return _gain_from(0.0, column, counts, row_value, k, threshold, col_ptr, col_rows,
                      col_vals)


@jit
def add_surrogate_gains(gains, eligible, counts, row_value, k, threshold, col_ptr, col_rows,
                        col_vals):
    """Add to ``gains`` (n,) the `surrogate_gain` of every eligible column of a CSC block
    (n = col_ptr.size − 1 columns), in place; O(nnz)."""
    for i in range(col_ptr.size - 1):
        if eligible[i]:
            gains[i] = _gain_from(gains[i], i, counts, row_value, k, threshold, col_ptr,
                                  col_rows, col_vals)


def surrogate_gains(eligible, counts, row_value, k, threshold, col_ptr, col_rows, col_vals):
    """(N,) `surrogate_gain` of every eligible candidate (0 elsewhere), O(nnz)."""
    gains = np.zeros(col_ptr.size - 1)
    add_surrogate_gains(gains, eligible, counts, row_value, k, threshold, col_ptr, col_rows,
                        col_vals)
    return gains


@functools.cache  # once per process: also called inside timed helpers
def warm_up_kernels() -> None:
    """Compile (or load) this module's kernels on a tiny problem."""
    model, scoring, state = cov.tiny()
    add_surrogate_gains(np.zeros(3), np.ones(3, bool), state.counts, scoring.row_value,
                        model.k, model.threshold, *model.columns)
    surrogate_gain(1, state.counts, scoring.row_value, model.k, model.threshold,
                   *model.columns)
    removal_delta_from(0.0, 0, state.counts, scoring.row_value, model.threshold,
                       *model.columns)
    apply_column_from(0.0, 1, 1.0, state.counts.copy(), scoring.row_value, model.threshold,
                      *model.columns)



class Stopped(Exception):
    """A streamed pass cut short: ``Columns.stop()`` (the solve's clock) said stop."""


class Columns:
    """Gains and additions of candidates' columns (module docstring). ``width``: how many
    candidates a caller should ask for at once, ``growth`` the factor to widen by while
    that is not enough; ``evaluations``: gains computed so far."""

    width = 1
    growth = 1

    def __init__(self, model: cov.CoverageModel, row_value: np.ndarray) -> None:
        self.model, self.row_value = model, row_value
        self.stop = _never  # consulted between blocks (streamed): raise `Stopped` when true
        self.evaluations = 0
        self.entries = 0
        self.blocks_read = 0

    @property
    def work(self) -> dict[str, int]:
        """``evaluations`` (single-candidate gains), ``entries`` (non-zeros they read) and
        ``blocks_read`` (blocks read from an out-of-core source, additions and the prune
        included)."""
        return {"evaluations": self.evaluations, "entries": self.entries,
                "blocks_read": self.blocks_read}

    def gains(self, mask: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """(N,) gains of the candidates in ``mask`` ((N,) bool; 0 elsewhere)."""
        raise NotImplementedError

    def gains_of(self, candidates: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """Gains of the candidate indices ``candidates`` (same order)."""
        mask = np.zeros(self.model.n_candidates, bool)
        mask[candidates] = True
        return self.gains(mask, counts)[candidates]

    def apply(self, candidate: int, sign: float, counts: np.ndarray) -> float:
        """Add (+1) or remove (−1) ``candidate``'s column from ``counts``; returns ΔW."""
        raise NotImplementedError

    def removal_delta(self, candidate: int, counts: np.ndarray) -> float:
        """ΔW (≤ 0) of removing the chosen ``candidate`` from ``counts`` (left untouched):
        greedy's MIN prune."""
        raise NotImplementedError


class MemoryColumns(Columns):
    """The columns of the in-memory CSC."""

    def __init__(self, model: cov.CoverageModel, row_value: np.ndarray) -> None:
        super().__init__(model, row_value)
        self.sizes = np.diff(model.col_ptr)

    def gains(self, mask: np.ndarray, counts: np.ndarray) -> np.ndarray:
        self.evaluations += int(mask.sum())
        self.entries += int(self.sizes[mask].sum())
        return surrogate_gains(mask, counts, self.row_value, self.model.k, self.model.threshold,
                               *self.model.columns)

    def gains_of(self, candidates: np.ndarray, counts: np.ndarray) -> np.ndarray:
        if len(candidates) != 1:
            return super().gains_of(candidates, counts)
        candidate = int(candidates[0])
        self.evaluations += 1
        self.entries += int(self.sizes[candidate])
        return np.array([surrogate_gain(candidate, counts, self.row_value, self.model.k,
                                        self.model.threshold, *self.model.columns)])

    def apply(self, candidate: int, sign: float, counts: np.ndarray) -> float:
        return apply_column(candidate, sign, counts, self.row_value, self.model.threshold,
                            *self.model.columns)

    def removal_delta(self, candidate: int, counts: np.ndarray) -> float:
        return removal_delta_from(0.0, candidate, counts, self.row_value,
                                  self.model.threshold, *self.model.columns)


class StreamedColumns(Columns):
    """The columns of an out-of-core problem, read block by block."""

    width = 64
    growth = 2

    def __init__(self, model: cov.CoverageModel, row_value: np.ndarray, source) -> None:
        super().__init__(model, row_value)
        self.source = source

    def gains(self, mask: np.ndarray, counts: np.ndarray) -> np.ndarray:
        gains = np.zeros(self.model.n_candidates)
        self.evaluations += int(mask.sum())
        for block in self._blocks(mask):
            lo, hi = block.cam_lo, block.cam_hi
            ptr = block.column_ptr()
            local = mask[lo:hi]
            self.entries += int(np.diff(ptr)[local].sum())
            add_surrogate_gains(gains[lo:hi], local, counts, self.row_value, self.model.k,
                                self.model.threshold, ptr, block.rows, block.vals)
        return gains

    def _blocks(self, mask: np.ndarray):
        """The source's blocks holding ``mask``'s candidates; `Stopped` when told to stop
        (a stop inside `apply` leaves ``counts`` half updated: the caller drops it)."""
        for block in self.source.blocks(mask):
            if self.stop():
                raise Stopped
            self.blocks_read += 1
            yield block

    def _column(self, candidate: int):
        """(ptr (2,), rows, vals) of ``candidate``'s entries in each block holding it, in
        row order."""
        mask = np.zeros(self.model.n_candidates, bool)
        mask[candidate] = True
        for block in self._blocks(mask):
            ptr = np.searchsorted(block.cols, [candidate, candidate + 1]).astype(np.int64)
            yield ptr, block.rows, block.vals

    def apply(self, candidate: int, sign: float, counts: np.ndarray) -> float:
        delta = 0.0
        for column in self._column(candidate):
            delta = apply_column_from(delta, 0, sign, counts, self.row_value,
                                      self.model.threshold, *column)
        return delta

    def removal_delta(self, candidate: int, counts: np.ndarray) -> float:
        delta = 0.0
        for column in self._column(candidate):
            delta = removal_delta_from(delta, 0, counts, self.row_value, self.model.threshold,
                                       *column)
        return delta


def _never() -> bool:
    return False


def columns_of(problem: Problem, model: cov.CoverageModel, row_value: np.ndarray) -> Columns:
    """The `Columns` of ``problem``: streamed when it is out of core, else in memory."""
    if problem.out_of_core:
        return StreamedColumns(model, row_value, problem.matrix)
    return MemoryColumns(model, row_value)
