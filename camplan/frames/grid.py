"""Discrete pan/tilt frame selection by summed-area tables of the plateau functions.

Problem (001 §4.1): the best frame whose centre lies on a given nx × ny pan/tilt grid, at each
zoom level. For a fixed size z the total is Σ_i k_i · ox_i(x) · oy_i(y) (`resolution_form`),
and each overlap length is a sum of four ramps, ox_i(x) = Σ_a σ_a (x − a)₊ with
a ∈ {x0_i ∓ W/2, x1_i ∓ W/2}, σ = +1, −1, −1, +1. So the total is a sum over 16n points
(a, b) of σ_a σ_b k_i (x − a)₊ (y − b)₊ = σσk (xy − bx − ay + ab) over the points dominated by
(x, y): four dominance sums (of σσk, σσk·b, σσk·a, σσk·ab). Binning the points into the grid
and taking 2-D prefix sums (integral images) gives all nx·ny values in O(n + nx·ny) per zoom
level, O(m(n + nx·ny)) in all, exact up to rounding.

The seed answers the same dominance sums with an ECDF tree (Zhang et al.'s functional box sum)
in O((n + m·nx·ny) log² n): a tree is needed for arbitrary query points, but on a grid known
in advance every query is a prefix of one table, so the log² n factor (and the tree) go.
"""

from __future__ import annotations

import numpy as np

from camplan import interrupt
from camplan.frames._plateau import zoom_values
from camplan.frames.brute import grid_axes
from camplan.frames.metrics import discount, resolution_form, total
from camplan.frames.model import Camera, Frame, Requests, Solution

__all__ = ["METHODS", "grid", "grid_values"]

_SIGNS = np.array([1.0, -1.0, -1.0, 1.0])


def _ramps(low: np.ndarray, high: np.ndarray, half: float, origin: float) -> np.ndarray:
    """Ramp start points (n, 4) of the overlap length on one axis, relative to ``origin``."""
    return np.column_stack([low - half, low + half, high - half, high + half]) - origin


def grid_values(requests: Requests, camera: Camera, xs: np.ndarray, ys: np.ndarray, z: float,
                *, metric: str = "giom", b: float = 1.0, weights=None) -> np.ndarray:
    """Total satisfaction of every frame (xs[i], ys[j], z) → array (len(xs), len(ys)).

    ``xs`` and ``ys`` must be sorted ascending (any spacing).
    """
    k, z_eff, b_eff = resolution_form(requests, metric, b, weights, camera.aspect)
    k = k * discount(z_eff, np.float64(z), b_eff)
    x_origin, y_origin = float(xs[0]), float(ys[0])
    a = _ramps(requests.x0, requests.x1, 0.5 * camera.aspect[0] * z, x_origin)  # (n, 4)
    c = _ramps(requests.y0, requests.y1, 0.5 * camera.aspect[1] * z, y_origin)
    gx, gy = np.asarray(xs, float) - x_origin, np.asarray(ys, float) - y_origin
    # the point (a, c) counts for every grid node at or after it on both axes
    ia = np.searchsorted(gx, a, side="left")  # (n, 4)
    ic = np.searchsorted(gy, c, side="left")
    weight = (k[:, None, None] * _SIGNS[None, :, None] * _SIGNS[None, None, :])  # (n, 4, 4)
    ia3, ic3 = np.broadcast_to(ia[:, :, None], weight.shape), np.broadcast_to(ic[:, None, :],
                                                                              weight.shape)
    a3, c3 = np.broadcast_to(a[:, :, None], weight.shape), np.broadcast_to(c[:, None, :],
                                                                           weight.shape)
    keep = (ia3 < gx.size) & (ic3 < gy.size)
    cell = (ia3 * gy.size + ic3)[keep]
    w, av, cv = weight[keep], a3[keep], c3[keep]
    size = gx.size * gy.size

    def table(values: np.ndarray) -> np.ndarray:
        hist = np.bincount(cell, weights=values, minlength=size).reshape(gx.size, gy.size)
        return hist.cumsum(axis=0).cumsum(axis=1)

    s1, sc, sa, sac = table(w), table(w * cv), table(w * av), table(w * av * cv)
    X, Y = gx[:, None], gy[None, :]
    return X * Y * s1 - X * sc - Y * sa + sac


def grid(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
         weights: np.ndarray | None = None, nx: int = 101, ny: int = 101, nz: int = 41
         ) -> Solution:
    """Best frame of the same nx × ny × m grid as `brute`, by summed-area tables.

    Metrics iom, giom, crr (IoU is not a sum of plateaus). Exact on the grid; guarantee 1.0
    (no bound on the continuous optimum).
    """
    xs, ys = grid_axes(camera, nx, ny)
    zs = zoom_values(camera, nz)
    best, best_frame = -np.inf, None
    for z in zs:
        interrupt.check()
        values = grid_values(requests, camera, xs, ys, float(z), metric=metric, b=b,
                             weights=weights)
        i, j = np.unravel_index(int(np.argmax(values)), values.shape)
        if values[i, j] > best:
            best, best_frame = values[i, j], Frame(float(xs[i]), float(ys[j]), float(z))
    value = float(total(requests, [best_frame], metric, b, weights, camera.aspect)[0])
    return Solution(best_frame, value, 1.0, xs.size * ys.size * zs.size)


METHODS = {"grid": grid}
