"""Input checks and small result types of `camplan.problems.problem`: array coercion and
validation (one message per bad field), `Feasibility`, `UnreachableSamplesError`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from camplan.problems.families import _index_sets_to_matrix

__all__ = ["Feasibility", "UnreachableSamplesError", "as_csr", "few", "group_matrix",
           "index_array", "optional_array", "readonly"]


class UnreachableSamplesError(ValueError):
    """A MIN problem asks for samples that no choice of candidates can see k times.

    Attributes: ``indices`` (rows of the problem), ``target_ids`` (indices in the original
    sample set), ``positions`` ((n, 3) metres, or None when the problem has no positions).
    """

    def __init__(self, message: str, indices: np.ndarray, target_ids: np.ndarray,
                 positions: np.ndarray | None) -> None:
        super().__init__(message)
        self.indices = indices
        self.target_ids = target_ids
        self.positions = positions


@dataclass(frozen=True)
class Feasibility:
    """Result of `Problem.is_feasible`: truthy when feasible; ``reasons`` says what is violated.

    Unpacks as a pair: ``ok, reasons = problem.is_feasible(placement)``.
    """

    feasible: bool
    reasons: tuple[str, ...] = ()

    def __bool__(self) -> bool:
        return self.feasible

    def __iter__(self):
        return iter((self.feasible, self.reasons))

    def __str__(self) -> str:
        return "feasible" if self.feasible else "infeasible: " + "; ".join(self.reasons)


def readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def as_csr(matrix: Any) -> sp.csr_matrix:
    """Canonical CSR float64 copy: sorted indices, no explicit zeros, no duplicates."""
    if sp.issparse(matrix):
        result = sp.csr_matrix(matrix, dtype=np.float64, copy=True)
    else:
        dense = np.asarray(matrix, dtype=np.float64)
        if dense.ndim != 2:
            raise ValueError(
                f"coverage matrix must be 2-D (targets × candidates), got {dense.ndim}-D"
            )
        result = sp.csr_matrix(dense)
    result.sum_duplicates()
    result.eliminate_zeros()
    result.sort_indices()
    return result


def group_matrix(
    groups: Any, n_candidates: int, what: str, drop_singletons: bool
) -> sp.csr_matrix:
    """(G, N) 0/1 membership matrix from labels, index sets or a sparse matrix.

    Accepted forms: None; an (N,) integer label array (negative = in no group); a sequence of
    candidate-index arrays; a (G, N) sparse 0/1 matrix.
    """
    if groups is None:
        return sp.csr_matrix((0, n_candidates))
    if sp.issparse(groups):
        matrix = sp.csr_matrix(groups != 0, dtype=np.float64)
        if matrix.shape[1] != n_candidates:
            raise ValueError(
                f"{what}: matrix has {matrix.shape[1]} columns, expected {n_candidates}"
            )
    else:
        try:
            labels = np.asarray(groups)
        except ValueError:  # ragged sequence of index sets
            labels = None
        if labels is not None and labels.ndim == 1 and labels.dtype.kind in "iu" \
                and labels.size == n_candidates and labels.dtype != object:
            grouped = np.flatnonzero(labels >= 0)
            _, row = np.unique(labels[grouped], return_inverse=True)
            matrix = sp.csr_matrix(
                (np.ones(grouped.size), (row, grouped)),
                shape=(int(row.max()) + 1 if row.size else 0, n_candidates),
            )
        else:
            matrix = _index_sets_to_matrix(list(groups), n_candidates, what)
    matrix.sum_duplicates()
    matrix.data[:] = 1.0
    sizes = np.diff(matrix.indptr)
    keep = sizes >= (2 if drop_singletons else 1)
    if not drop_singletons and np.any(sizes == 0):
        raise ValueError(f"{what}: an exactly-one group without candidates can never be satisfied")
    return matrix[keep] if not keep.all() else matrix


def optional_array(value: Any, shape: tuple[int, ...], what: str) -> np.ndarray | None:
    if value is None:
        return None
    array = np.array(value, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be finite")
    return readonly(array)


def index_array(value: Any, n: int, what: str) -> np.ndarray:
    if value is None:
        return readonly(np.zeros(0, np.int64))
    array = np.asarray(value)
    if array.dtype == bool:
        if array.shape != (n,):
            raise ValueError(f"{what}: a boolean mask must have shape ({n},), got {array.shape}")
        array = np.flatnonzero(array)
    array = np.unique(array.astype(np.int64).ravel())
    if array.size and (array[0] < 0 or array[-1] >= n):
        raise ValueError(f"{what}: candidate indices must lie in [0, {n})")
    return readonly(array)


def few(indices: np.ndarray, limit: int = 8) -> str:
    shown = ", ".join(str(int(i)) for i in indices[:limit])
    return shown + (f", … ({len(indices)} in all)" if len(indices) > limit else "")
