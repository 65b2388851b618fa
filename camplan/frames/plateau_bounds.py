"""Plateau sums on one axis and their upper bounds, shared by the exact fixed-zoom methods.

Along one axis a request's overlap length with a frame of half-extent h is a trapezoid in the
frame's centre with 4 ramp points (low − h, low + h, high − h, high + h); a total over requests
is piecewise linear between the sorted ramp points (`ramp_points`). `cell_bounds` bounds a
product-form total Σ_i k_i · ox_i · oy_i on cells of centres (strips of sorted candidate
centres, `strips`). Used by `corners` (plateau vertex traversal) and `fixed_size` (002 §4).
Lengths in panorama units; shapes are given per function.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["cell_bounds", "ramp_points", "strips"]

_SIGNS = np.array([1.0, -1.0, -1.0, 1.0])


def ramp_points(low, high, half):
    """Sorted ramp points (4n,) of the overlap length on one axis, with signs (4n,) ±1 and
    requests (4n,): ``low``/``high`` (n,) the requests' edges, ``half`` the frame's half-extent."""
    points = np.column_stack([low - half, low + half, high - half, high + half]).ravel()
    signs = np.tile(_SIGNS, low.size)
    owner = np.repeat(np.arange(low.size), 4)
    order = np.argsort(points, kind="stable")
    return points[order], signs[order], owner[order]


@njit(cache=True, nogil=True)
def _max_overlap(lo, hi, r0, r1, half):
    """Max over centres in [lo, hi] of the overlap length of a frame of half-extent ``half``
    with [r0, r1]: the trapezoid's top when the interval meets it, else the nearer end."""
    top_lo, top_hi = min(r0 + half, r1 - half), max(r0 + half, r1 - half)
    if lo <= top_hi and hi >= top_lo:
        return min(2.0 * half, r1 - r0)
    x = hi if hi < top_lo else lo
    return max(min(x + half, r1) - max(x - half, r0), 0.0)


@njit(cache=True, nogil=True)
def cell_bounds(x_lo, x_hi, rx0, rx1, half_w, y_lo, y_hi, ry0, ry1, half_h, k):
    """cell[p, q] = Σ_i k_i · max_{x ∈ strip p} ox_i · max_{y ∈ strip q} oy_i  (≥ any value
    of a frame centred in the cell); only the cells a request reaches are touched."""
    cell = np.zeros((x_lo.size, y_lo.size))
    mx, my = np.empty(x_lo.size), np.empty(y_lo.size)
    for i in range(k.size):
        if k[i] == 0.0:
            continue
        for p in range(x_lo.size):
            mx[p] = k[i] * _max_overlap(x_lo[p], x_hi[p], rx0[i], rx1[i], half_w)
        for q in range(y_lo.size):
            my[q] = _max_overlap(y_lo[q], y_hi[q], ry0[i], ry1[i], half_h)
        for p in range(x_lo.size):
            if mx[p] > 0.0:
                for q in range(y_lo.size):
                    cell[p, q] += mx[p] * my[q]
    return cell


def strips(values: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split sorted ``values`` into ≤ count runs: (strip of each value, run lows, run highs)."""
    label = (np.arange(values.size) * count) // values.size
    first = np.diff(label, prepend=-1) != 0
    starts = np.flatnonzero(first)
    ends = np.append(starts[1:], values.size) - 1
    return np.cumsum(first) - 1, values[starts], values[ends]
