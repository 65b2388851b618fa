"""Reading benchmark instances from other communities into a `camplan.Problem`.

`read_orlib_scp` reads J. E. Beasley's OR-Library set-covering files (scp41 … scpnrh5)::

    rows columns
    cost_1 cost_2 … cost_columns
    count_1  column … column        (the 1-based columns covering row 1)
    count_2  column … column
    …

Numbers are separated by any whitespace and wrap over lines arbitrarily, so the file is read
as one stream of numbers. The result is a weighted MIN problem: every row is a target sample
that must be seen once (k = 1) and every column a candidate with its cost.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from camplan.problems import Problem

__all__ = ["OrlibFormatError", "read_orlib_scp"]


class OrlibFormatError(ValueError):
    """An OR-Library file is truncated, malformed or inconsistent. The message is one line
    and starts with the file name."""

    def __init__(self, path: str | os.PathLike, problem: str) -> None:
        self.path = str(path)
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{self.path}: {self.problem}")


def _numbers(path: Path) -> np.ndarray:
    """Every whitespace-separated token of the file as a float (one vectorized parse)."""
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise OrlibFormatError(path, f"cannot read the file ({error.strerror or error})") from None
    tokens = raw.split()
    if not tokens:
        raise OrlibFormatError(path, "the file is empty")
    try:
        return np.array(tokens, dtype=np.float64)
    except ValueError:
        pass
    for position, token in enumerate(tokens):  # find the culprit for the message
        try:
            float(token)
        except ValueError:
            shown = token[:20].decode("utf-8", "replace")
            line = raw[: raw.find(token)].count(b"\n") + 1 if raw.find(token) >= 0 else "?"
            raise OrlibFormatError(
                path, f"not a number: {shown!r} (number {position + 1}, line {line}); "
                      f"expected an OR-Library set-covering file") from None
    raise AssertionError("unreachable")  # pragma: no cover


def _integers(path: Path, values: np.ndarray, what: str) -> np.ndarray:
    if values.size and not np.all(np.isfinite(values) & (values == np.round(values))):
        bad = values[~(np.isfinite(values) & (values == np.round(values)))][0]
        raise OrlibFormatError(path, f"{what} must be whole numbers, found {bad:g}")
    return values.astype(np.int64)


def read_orlib_scp(path: str | os.PathLike) -> Problem:
    """A weighted MIN problem (k = 1, column costs) from a Beasley set-covering file.

    The coverage matrix has one row per OR-Library row and one column per OR-Library column
    (0-based: OR-Library column c is candidate c − 1). Raises `OrlibFormatError` (a
    `ValueError` whose one-line message names the file) for a missing, empty, truncated or
    malformed file, a column index out of range, or numbers left over after the last row.
    """
    path = Path(path)
    numbers = _numbers(path)
    if numbers.size < 2:
        raise OrlibFormatError(path, "truncated: the first line must give the number of rows "
                                     "and the number of columns")
    n_rows, n_columns = _integers(path, numbers[:2], "the row and column counts")
    if n_rows < 1 or n_columns < 1:
        raise OrlibFormatError(path, f"the header must give at least one row and one column, "
                                     f"got {n_rows} rows and {n_columns} columns")
    body = 2 + n_columns
    if numbers.size < body:
        raise OrlibFormatError(path, f"truncated: the header announces {n_columns} column "
                                     f"costs but the file ends after {numbers.size - 2}")
    costs = numbers[2:body]
    if not np.all(np.isfinite(costs)) or np.any(costs < 0):
        raise OrlibFormatError(path, "column costs must be finite numbers >= 0")
    rest = numbers[body:]

    # Walk the rows: each starts with its count. The loop is over rows (not non-zeros), and
    # only reads one number per row.
    starts = np.empty(n_rows, np.int64)
    counts = np.empty(n_rows, np.int64)
    position = 0
    for row in range(n_rows):
        if position >= rest.size:
            raise OrlibFormatError(path, f"truncated: the header announces {n_rows} rows but "
                                         f"the file ends after {row}")
        count = rest[position]
        if count != int(count) or count < 0:
            raise OrlibFormatError(path, f"row {row + 1}: the number of covering columns must "
                                         f"be a whole number >= 0, got {count:g}")
        counts[row] = int(count)
        starts[row] = position + 1
        position += 1 + int(count)
        if position > rest.size:
            raise OrlibFormatError(path, f"truncated: row {row + 1} of {n_rows} announces "
                                         f"{int(count)} columns but the file ends after "
                                         f"{rest.size - starts[row]}")
    if position != rest.size:
        extra = rest.size - position
        raise OrlibFormatError(path, f"{extra} number{'s' if extra > 1 else ''} left over after "
                                     f"the last of the {n_rows} rows; is the header right?")

    # Gather every row's column list at once.
    offsets = np.repeat(starts - np.cumsum(np.r_[0, counts[:-1]]), counts)
    columns = _integers(path, rest[offsets + np.arange(counts.sum())], "column indices")
    if columns.size and (columns.min() < 1 or columns.max() > n_columns):
        bad = columns[(columns < 1) | (columns > n_columns)][0]
        row = int(np.searchsorted(np.cumsum(counts), np.flatnonzero(columns == bad)[0],
                                  side="right")) + 1
        raise OrlibFormatError(path, f"row {row}: column {bad} is out of range 1…{n_columns}")
    rows = np.repeat(np.arange(n_rows), counts)
    matrix = sp.csr_matrix((np.ones(columns.size), (rows, columns - 1)),
                           shape=(n_rows, n_columns))
    matrix.data[:] = 1.0  # a column listed twice in a row still covers it once
    return Problem.from_coverage(matrix, sense="min", k=1, costs=costs)
