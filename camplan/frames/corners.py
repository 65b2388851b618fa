"""Exact frame selection with continuous pan/tilt and discrete zoom: plateau vertex traversal.

Problem (001 §4.2, 000 §4.4.2): maximise s(x, y, z) = Σ_i w_i s_i over the reachable box of
centres and the m zoom levels. By the virtual-corner lemma (001 Lemma 1, 000 Lemma 6, with
the range boundary added — see `_plateau`) the optimum is centred at a candidate (x̃, ỹ): x̃ a
concave plateau edge or a pan bound, ỹ likewise. PVT / "virtual corner traversal" walks, for
each zoom level and each candidate x̃, the 4n sorted horizontal plateau edges once: along the
line x = x̃ the total is piecewise linear in y, s(ỹ) = ỹ·Σ c σ − Σ c σ b over the ramp points
b ≤ ỹ, so one pass gives it at every candidate ỹ — O(n) per line, O(n²m) in all.

What this implementation adds, keeping the answer exact: bounds that let most of the work go.
Per zoom level, the candidate centres are cut into ≤ 64 × 64 cells with the bound
Σ_i k_i · max_cell ox_i · max_cell oy_i (`plateau_bounds.cell_bounds`); levels are visited in
decreasing cell maximum and skipped once it cannot beat the best value found. In a visited level
every line x = x̃ gets min(its strip's cell bound, U(x̃) = Σ_i k_i · ox_i(x̃) · min(H, h_i)) (U for
all lines by one sorted prefix sum); lines are walked in decreasing bound and the walk stops at
the first that cannot win. The worst case stays O(n²m); clustered requests (the seeds' generator)
prune most lines and levels. The line walk and the cell bounds are compiled with numba.

Metrics iom, giom and crr (sums of plateaus). IoU satisfies the same lemma but is not
piecewise linear, so for IoU this falls back to evaluating all candidates (`brute_corners`,
O(n³m)).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan import interrupt
from camplan.errors import StudyError
from camplan.frames._plateau import candidate_axes
from camplan.frames.brute import brute_corners
from camplan.frames.metrics import check_metric, discount, resolution_form, total
from camplan.frames.model import Camera, Frame, Requests, Solution
from camplan.frames.plateau_bounds import cell_bounds, ramp_points, strips

__all__ = ["METHODS", "corners"]

#: Cells per axis of the coarse upper-bound table (pruning only; any value stays exact).
_CELLS = 64


@njit(cache=True, nogil=True)
def _walk_lines(order, xs, bound, k, rx0, rx1, half_w, yb, ysig, yreq, ys, best):
    """Visit the lines x = xs[order[t]] while their bound beats ``best``; walk each in y.

    ``yb`` are the sorted horizontal ramp points (4n) with signs ``ysig`` and requests
    ``yreq``; ``ys`` the sorted candidate centres. Returns (best, x, y, evaluations).
    """
    n = k.size
    c = np.empty(n)
    best_x, best_y, evaluations = np.nan, np.nan, 0
    for t in range(order.size):
        j = order[t]
        if bound[j] <= best:
            break
        x = xs[j]
        for i in range(n):
            overlap = min(x + half_w, rx1[i]) - max(x - half_w, rx0[i])
            c[i] = k[i] * overlap if overlap > 0.0 else 0.0
        p, slope, offset = 0, 0.0, 0.0
        for q in range(ys.size):
            y = ys[q]
            while p < yb.size and yb[p] <= y:
                weight = c[yreq[p]] * ysig[p]
                slope += weight
                offset += weight * yb[p]
                p += 1
            value = y * slope - offset
            evaluations += 1
            if value > best:
                best, best_x, best_y = value, x, y
    return best, best_x, best_y, evaluations


def _line_bounds(xs, k_height, rx0, rx1, half_w):
    """U(x) = Σ_i k_height_i · ox_i(x) at every x in xs, by one sorted prefix sum."""
    points, signs, owner = ramp_points(rx0, rx1, half_w)
    weight = k_height[owner] * signs
    slope = np.concatenate([[0.0], np.cumsum(weight)])
    offset = np.concatenate([[0.0], np.cumsum(weight * points)])
    at = np.searchsorted(points, xs, side="right")
    return np.maximum(xs * slope[at] - offset[at], 0.0)


def _cells(requests, camera, z, k, origin):
    """First stage of a zoom level: candidates and the cell bounds (coordinates relative to
    origin). Centres are cut into ≤ 64 × 64 cells and cell (p, q) gets
    Σ_i k_i · max_p ox_i · max_q oy_i (`plateau_bounds.cell_bounds`); its maximum bounds the
    whole level."""
    xs, ys = candidate_axes(requests, camera, z)
    half_w, half_h = 0.5 * camera.aspect[0] * z, 0.5 * camera.aspect[1] * z
    rx0, rx1 = requests.x0 - origin[0], requests.x1 - origin[0]
    ry0, ry1 = requests.y0 - origin[1], requests.y1 - origin[1]
    xs, ys = xs - origin[0], ys - origin[1]
    strip, x_lo, x_hi = strips(xs, _CELLS)
    _, y_lo, y_hi = strips(ys, _CELLS)
    cell = cell_bounds(x_lo, x_hi, rx0, rx1, half_w, y_lo, y_hi, ry0, ry1, half_h, k)
    return dict(xs=xs, ys=ys, k=k, rx0=rx0, rx1=rx1, ry0=ry0, ry1=ry1, half_w=half_w,
                half_h=half_h, strip_bound=cell.max(axis=1)[strip])


def _lines(level):
    """Second stage, only for levels that can still win: each line's bound is the smaller of
    U(x̃) and its strip's cell bound; the y ramp points for the walk."""
    height = np.minimum(2 * level["half_h"], level["ry1"] - level["ry0"])
    bound = _line_bounds(level["xs"], level["k"] * height, level["rx0"], level["rx1"],
                         level["half_w"])
    bound = np.minimum(bound, level["strip_bound"])
    yb, ysig, yreq = ramp_points(level["ry0"], level["ry1"], level["half_h"])
    return dict(order=np.argsort(-bound, kind="stable"), xs=level["xs"], bound=bound,
                k=level["k"], rx0=level["rx0"], rx1=level["rx1"], half_w=level["half_w"],
                yb=yb, ysig=ysig, yreq=yreq, ys=level["ys"])


def corners(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
            weights: np.ndarray | None = None) -> Solution:
    """Exact best frame for a camera with zoom levels (plateau vertex traversal, O(n²m))."""
    if not camera.discrete:
        raise StudyError("corners needs zoom_levels; for a continuous zoom range use bvc, "
                         "vc-ic or vc-ic-ds", field="camera.zoom")
    if check_metric(metric, b) and metric == "iou":
        return brute_corners(requests, camera, metric=metric, b=b, weights=weights)
    coefficient, z_eff, b_eff = resolution_form(requests, metric, b, weights, camera.aspect)
    origin = (camera.pan[0], camera.tilt[0])
    levels = []
    for z in camera.zoom_levels:
        k = coefficient * discount(z_eff, np.float64(z), b_eff)
        levels.append((z, _cells(requests, camera, z, k, origin)))
    levels.sort(key=lambda item: -item[1]["strip_bound"].max())
    best, best_frame, evaluations = -np.inf, None, 0
    for z, level in levels:
        interrupt.check()
        if level["strip_bound"].max() <= best:
            break
        found, x, y, count = _walk_lines(best=best, **_lines(level))
        evaluations += count
        if found > best:
            best, best_frame = found, (x + origin[0], y + origin[1], z)
    frame = camera.clip(best_frame)  # only rounding can move it
    value = float(total(requests, [frame], metric, b, weights, camera.aspect)[0])
    return Solution(Frame(*frame), value, 0.0, evaluations)


METHODS = {"corners": corners}
