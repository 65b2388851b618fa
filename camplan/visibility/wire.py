"""The compact wire format of a build's per-sample arrays: a field sent once per position
when every position repeats it bit for bit, else whole.

:class:`~.tiles.BuildContext` pickles its target fields through :func:`pack` and rebuilds
them with :func:`unpack`, so a Dask worker receives a district's targets in a fraction of
their size in memory and still gets the same bits.
"""

from __future__ import annotations

import numpy as np


def bits_equal(a: np.ndarray, b: np.ndarray) -> bool:
    """Same shape, dtype and bytes (NaN equal to NaN, −0.0 not equal to 0.0); either may be
    a strided or broadcast view (compared as unsigned integers of the item's size, without
    copying)."""
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.itemsize not in (1, 2, 4, 8):
        return np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
    unsigned = np.dtype(f"u{a.dtype.itemsize}")
    return bool(np.array_equal(a.view(unsigned), b.view(unsigned)))


def pack(values: np.ndarray, period: int) -> tuple:
    """``("tile", first)`` when ``values`` (1-D) is its first ``period`` entries repeated,
    bit for bit; else ``("raw", values)``. ``("steps", step, size)`` (made by the caller) is
    ``arange(size) * step``."""
    if period > 0 and values.size % period == 0 and values.size:
        rows = values.reshape(values.size // period, period)
        if bits_equal(rows, np.broadcast_to(rows[0], rows.shape)):
            return ("tile", values[:period].copy())
    return ("raw", values)


def unpack(packed: tuple, repeats: int = 0) -> np.ndarray:
    """The array :func:`pack` packed (``repeats``: how many times a tile repeats)."""
    kind = packed[0]
    if kind == "tile":
        return np.tile(packed[1], repeats)
    if kind == "steps":
        return np.arange(packed[2], dtype=np.int64) * packed[1]
    return packed[1]
