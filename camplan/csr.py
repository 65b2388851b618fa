"""Structural check of a sparse matrix (CSR) before any compiled kernel reads it.

A CSR matrix built from raw arrays (``csr_matrix((data, indices, indptr))``) is not checked
by scipy: negative or out-of-range column indices, a non-monotone ``indptr`` or NaN values
pass, and a numba kernel that trusts them reads or writes outside its arrays. This one
function is the boundary every such matrix crosses.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def check_csr_structure(matrix: sp.csr_matrix | sp.csr_array) -> None:
    """Raise ``ValueError`` unless ``matrix`` (M, N) is a well-formed CSR matrix.

    Checks: 2-D non-negative shape, ``indptr`` of length M + 1 starting at 0, non-decreasing
    and ending at ``nnz``; ``indices`` integer and within [0, N); ``data`` numeric, finite and
    as long as ``indices``.
    """
    n_rows, n_columns = matrix.shape
    indptr, indices, data = matrix.indptr, matrix.indices, matrix.data
    if indptr.ndim != 1 or indptr.size != n_rows + 1:
        raise ValueError(f"indptr has {indptr.size} entries, expected rows + 1 = {n_rows + 1}")
    if not np.issubdtype(indices.dtype, np.integer) or not np.issubdtype(indptr.dtype,
                                                                         np.integer):
        raise ValueError("indices and indptr must be integers")
    if not (np.issubdtype(data.dtype, np.number) or data.dtype == np.bool_):
        raise ValueError(f"values must be numbers, got dtype {data.dtype}")
    if indptr[0] != 0 or np.any(np.diff(indptr) < 0):
        raise ValueError("indptr must start at 0 and never decrease")
    if indices.size != data.size or indptr[-1] != indices.size:
        raise ValueError(f"indptr ends at {indptr[-1]} but there are {indices.size} indices "
                         f"and {data.size} values")
    if indices.size and (indices.min() < 0 or indices.max() >= n_columns):
        bad = indices[(indices < 0) | (indices >= n_columns)][0]
        raise ValueError(f"column index {bad} is outside 0…{n_columns - 1}")
    if data.size and np.issubdtype(data.dtype, np.floating) and not np.all(np.isfinite(data)):
        raise ValueError("values must be finite (found NaN or infinity)")


def check_sparse_structure(matrix) -> None:
    """Raise ``ValueError`` unless a scipy sparse matrix of a compressed or coordinate format
    (csr, csc, bsr, coo) has indices within its shape and finite values; scipy converts
    such arrays without checking them, and a bad index crashes the interpreter."""
    fmt = matrix.format
    if fmt == "csr":
        check_csr_structure(matrix)
    elif fmt == "csc":
        check_csr_structure(matrix.T)
    elif fmt == "coo":
        n_rows, n_columns = matrix.shape
        row, col = np.asarray(matrix.row), np.asarray(matrix.col)
        if row.size != col.size or row.size != np.asarray(matrix.data).size:
            raise ValueError("row, col and data have different lengths")
        for name, index, size in (("row", row, n_rows), ("column", col, n_columns)):
            if index.size and (index.min() < 0 or index.max() >= size):
                bad = index[(index < 0) | (index >= size)][0]
                raise ValueError(f"{name} index {bad} is outside 0…{size - 1}")
        data = np.asarray(matrix.data)
        if data.size and np.issubdtype(data.dtype, np.floating) and not np.isfinite(
                data).all():
            raise ValueError("values must be finite (found NaN or infinity)")
    elif fmt == "bsr":
        blocks_r, blocks_c = matrix.blocksize
        shell = sp.csr_matrix((np.ones(matrix.indices.size), matrix.indices, matrix.indptr),
                              shape=(matrix.shape[0] // blocks_r, matrix.shape[1] // blocks_c))
        check_csr_structure(shell)
