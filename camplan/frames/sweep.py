"""The sweep ε-approximation of 002 §3: weighted rectangles and a segment tree, per zoom level.

For a fixed size z every satisfaction is a plateau over the frame centre p,
s_i(p) = K_i·ox_i(x)·oy_i(y) (`resolution_form`), with trapezoids ox_i, oy_i of height
mx_i, my_i. Each trapezoid is replaced from below by a staircase of nested level intervals at
the heights ℓ_j = mx_i·min(t(1 + e)^j, 1) (002 Lemma 3.2 slices the graph the same way), and
the product of two staircases is a set of M² weighted rectangles whose weight function g_i
satisfies g_i ≤ s_i everywhere and g_i ≥ (1 − ε_s)·s_i wherever both axes are above t of their
peak ((1 + e)² = 1/(1 − ε_s); 002 Definition 3.1 with t = ε/50). The maximally covered point
of all n·M² rectangles is found by sweeping x over the rectangles' left edges with a segment
tree over the y's (range add, global max): O(N log N), N = n·M² = O(n log²(1/ε)/ε²) per level
(002 Theorem 3.4).

Guarantee: 002 Lemma 3.3 (value ≥ (1 − 3ε_s)·optimum) argues through frames centred at the
optimum's corners, which a bounded pan/tilt range may not reach. So the bound returned is the
one proven for the reachable range: s(p) ≤ W(p)/(1 − ε_s) + t·Σ_i c_i for every p (c_i the
peak of s_i), hence optimum ≤ max_z (U_z/(1 − ε_s) + t·C_z) and guarantee = 1 − value / that;
with ε_s = ε/2 it is ≤ ε unless the lost tails t·C are large against the optimum. Discrete zoom
only (the seed's setting: one fixed size per level).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from camplan import interrupt
from camplan.errors import StudyError
from camplan.frames.metrics import check_weights, discount, resolution_form, total
from camplan.frames.model import Camera, Frame, Requests, Solution

__all__ = ["METHODS", "max_covered_point", "staircase", "sweep"]


def staircase(low: np.ndarray, high: np.ndarray, half: float, levels: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nested level intervals of the overlap-length trapezoids on one axis.

    low, high (n,): request edges; half: half the frame extent; levels (M,): increasing
    fractions of the peak in (0, 1]. Returns lo, hi (n, M), the interval where the overlap
    length ≥ level·peak, and the step heights Δ (n, M) whose nested sum is the staircase.
    """
    peak = np.minimum(high - low, 2.0 * half)[:, None]
    height = peak * levels[None, :]
    lo = (low - half)[:, None] + height
    hi = (high + half)[:, None] - height
    step = np.diff(height, axis=1, prepend=0.0)
    return lo, hi, step


@njit(cache=True)
def _sweep(xl, xr, ylo, yhi, w, ny):  # pragma: no cover - compiled
    """Max over points of Σ w over closed rectangles [xl, xr] × [ylo, yhi] (y as indices
    into ny sorted candidates): returns (value, x, y index)."""
    size = 1
    while size < ny:
        size *= 2
    tree = np.full(2 * size, -np.inf)
    lazy = np.zeros(2 * size)
    for i in range(ny):
        tree[size + i] = 0.0
    for p in range(size - 1, 0, -1):
        tree[p] = max(tree[2 * p], tree[2 * p + 1])
    by_start = np.argsort(xl, kind="mergesort")
    by_end = np.argsort(xr, kind="mergesort")
    n = xl.size
    best, best_x, best_y = -np.inf, 0.0, 0
    a = 0
    e = 0
    while a < n:
        x = xl[by_start[a]]
        while e < n and xr[by_end[e]] < x:  # closed rectangles: leave only after x passed
            r = by_end[e]
            _add(tree, lazy, size, ylo[r], yhi[r], -w[r])
            e += 1
        while a < n and xl[by_start[a]] == x:
            r = by_start[a]
            _add(tree, lazy, size, ylo[r], yhi[r], w[r])
            a += 1
        if tree[1] > best:
            best, best_x = tree[1], x
            p = 1
            while p < size:
                p = 2 * p if tree[2 * p] >= tree[2 * p + 1] else 2 * p + 1
            best_y = p - size
    return best, best_x, best_y


@njit(cache=True)
def _add(tree, lazy, size, left, right, value):  # pragma: no cover - compiled
    """Add value to leaves left..right (inclusive) and restore the maxima above them."""
    lo, hi = left + size, right + size + 1
    lo0, hi0 = lo, hi - 1
    while lo < hi:
        if lo & 1:
            tree[lo] += value
            lazy[lo] += value
            lo += 1
        if hi & 1:
            hi -= 1
            tree[hi] += value
            lazy[hi] += value
        lo >>= 1
        hi >>= 1
    for p in (lo0, hi0):
        p >>= 1
        while p >= 1:
            tree[p] = max(tree[2 * p], tree[2 * p + 1]) + lazy[p]
            p >>= 1


def max_covered_point(xl, xr, yl, yr, w) -> tuple[float, float, float]:
    """The point of maximum total weight of closed weighted rectangles → (weight, x, y).

    The maximum is at some rectangle's lower-left corner, so the sweep visits the left edges
    and the tree's leaves are the bottom edges.
    """
    ys = np.unique(yl)
    ylo = np.searchsorted(ys, yl, side="left")
    yhi = np.searchsorted(ys, yr, side="right") - 1
    value, x, j = _sweep(xl, xr, ylo, yhi, w, ys.size)
    return float(value), float(x), float(ys[j])


def sweep(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
          weights: np.ndarray | None = None, epsilon: float = 0.1,
          slices: int | None = None) -> Solution:
    """Best frame per zoom level by the weighted-rectangle sweep (002 §3), ε-approximate.

    slices: a fixed number M ≥ 2 of staircase levels per axis instead of the count ε needs
    (002 §5 ran M = 3); the guarantee returned is then the bound those levels prove.
    """
    if not camera.discrete:
        raise StudyError("the sweep works on fixed frame sizes; give zoom_levels (or use "
                         "lattice for a zoom range)", field="camera.zoom")
    if not 0.0 < epsilon < 1.0:
        raise StudyError(f"must be in (0, 1), got {epsilon}", field="epsilon")
    if metric == "iou":
        raise StudyError("the sweep needs iom, giom or crr", field="metric")
    weights = check_weights(weights, len(requests))
    eps_s, tail = 0.5 * epsilon, epsilon / 50.0
    growth = (1.0 - eps_s) ** -0.5
    count = math.ceil(math.log(1.0 / tail) / math.log(growth)) + 1
    if slices is not None:
        if int(slices) != slices or slices < 2:
            raise StudyError(f"must be an integer >= 2, got {slices}", field="slices")
        count = int(slices)
        growth = (1.0 / tail) ** (1.0 / (count - 1))
        eps_s = 1.0 - growth ** -2.0
    levels = np.unique(np.minimum(tail * growth ** np.arange(count), 1.0))
    k, z_eff, b_eff = resolution_form(requests, metric, b, weights, camera.aspect)
    best_value, best_frame, bound, rectangles = -math.inf, None, 0.0, 0
    for z in camera.zoom_levels:
        interrupt.check()
        kz = k * discount(z_eff, np.float64(z), b_eff)
        live = kz > 0
        if not np.any(live):
            continue
        half_w, half_h = 0.5 * camera.aspect[0] * z, 0.5 * camera.aspect[1] * z
        req = requests
        xlo, xhi, dx = staircase(req.x0[live], req.x1[live], half_w, levels)
        ylo, yhi, dy = staircase(req.y0[live], req.y1[live], half_h, levels)
        m = levels.size
        shape = (int(live.sum()), m, m)
        xl = np.broadcast_to(np.maximum(xlo, camera.pan[0])[:, :, None], shape).ravel()
        xr = np.broadcast_to(np.minimum(xhi, camera.pan[1])[:, :, None], shape).ravel()
        yl = np.broadcast_to(np.maximum(ylo, camera.tilt[0])[:, None, :], shape).ravel()
        yr = np.broadcast_to(np.minimum(yhi, camera.tilt[1])[:, None, :], shape).ravel()
        w = (kz[live][:, None, None] * dx[:, :, None] * dy[:, None, :]).ravel()
        keep = (xl <= xr) & (yl <= yr) & (w > 0)
        rectangles += int(keep.sum())
        peaks = kz[live] * dx.sum(axis=1) * dy.sum(axis=1)  # c_i = K_i·mx_i·my_i
        if not np.any(keep):
            bound = max(bound, tail * float(peaks.sum()))
            continue
        cover, x, y = max_covered_point(xl[keep], xr[keep], yl[keep], yr[keep], w[keep])
        bound = max(bound, cover / (1.0 - eps_s) + tail * float(peaks.sum()))
        frame = Frame(x, y, float(z))
        value = float(total(requests, np.array([frame]), metric, b, weights, camera.aspect)[0])
        if value > best_value:
            best_value, best_frame = value, frame
    if best_frame is None:  # nobody can be satisfied at any level
        best_frame = camera.clip((camera.pan[0], camera.tilt[0], camera.zoom_levels[0]))
        best_value = float(total(requests, np.array([best_frame]), metric, b, weights,
                                 camera.aspect)[0])
    guarantee = 0.0 if bound <= 0 else min(1.0, max(0.0, 1.0 - best_value / bound))
    return Solution(best_frame, best_value, guarantee, rectangles)


METHODS = {"sweep": sweep}
