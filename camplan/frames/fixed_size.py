"""Exact frame selection for fixed frame sizes: the batched sweep of 002 §4 (Theorem 4.3).

For one frame size z every supported satisfaction is s_i(x, y) = k_i·ox_i(x)·oy_i(y)
(`resolution_form`; iom, giom, crr), ox_i and oy_i the overlap lengths on each axis: piecewise
linear with 4 ramp points each, so S = Σ_i s_i is bilinear inside every cell of the grid of
the 8n ramp lines (002 §4, the arrangement 𝒢). The maximum is at a grid vertex (002 Lemma
4.1); with the range boundary, at a candidate centre of `_plateau` (x̃, ỹ). What this module
follows of 002 §4, and where it departs:

- the horizontal lines are the candidate ỹ's, cut into batches of k = ⌈√(#lines)⌉ consecutive
  lines; a vertical line sweeps the 4n x ramp points (the slope changes of every f_j(x) =
  S(x, y_j)) and stops at every candidate x̃;
- a request whose y ramp points all lie outside the open span of a batch has oy_i affine on
  the batch, so its x events are GLOBAL for the batch: they update, in O(1), the bilinear
  B(x, y) = (x·P1 − P0) + η·(x·Q1 − Q0) (η = y − the batch's first line); the others are LOCAL
  and update every line's own part g_j(x) = W_j + x·D_j in O(k) (a request is local to at
  most 4 batches);
- max_j f_j(x) = (x·P1 − P0) + max_j [u·η_j + g_j(x)], u = x·Q1 − Q0: the highest point of
  the points (η_j, g_j(x)) in direction (u, 1), i.e. an extreme-point query on their upper
  hull (002 Lemma 4.2), answered by binary search on the hull chain, O(log k);
- the hull is kinetic in the simplest way: at each rebuild (O(k): the η_j are sorted, so a
  monotone chain) every certificate of 002 Fig. 4 — each hull vertex above the segment of
  its neighbours, each hidden point below its hull edge — is linear in x, which gives the
  first x at which one fails; the chain answers queries up to that x and is rebuilt at the
  next query after it or after a local event. 002 instead repairs the hull in O(log² k) per
  event (Overmars–van Leeuwen); the rebuild costs O(k) and keeps the code short.

Work per zoom level, with k lines per batch and ~2n/k batches: O(n log k) per batch for its
global events and queries, O(k) per local event (≤ 16n of them over all batches) and O(k)
per rebuild; rebuilds ≤ local events + certificate failures. With O(k) failures per batch:
O(n^{3/2} log n), below the paper's O(n^{3/2} log³ n); the lazy rebuild's worst case (O(k)
failures between every two local events) is O(n²). ``prune`` (default) adds what `corners`
does: bounds that skip levels, batches and x strips that cannot win; without it every batch
is swept, as in 002.

Metrics iom, giom and crr (any b). IoU's s_i = a/(A_r + A_c − a) is not bilinear on the cells
and is refused; use `corners` or `brute-corners` for it. Discrete zoom only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from camplan import interrupt
from camplan.errors import StudyError
from camplan.frames._plateau import candidate_axes
from camplan.frames.metrics import check_metric, discount, resolution_form, total
from camplan.frames.model import Camera, Frame, Requests, Solution
from camplan.frames.plateau_bounds import cell_bounds, ramp_points, strips

__all__ = ["METHODS", "fixed_size"]

#: Relative size below which a certificate's rate of change counts as zero: a point rising
#: that slowly gains less than 1e-12 of the values over the whole sweep, so the chain keeps
#: answering instead of being rebuilt at every query (collinear points of identical requests).
_RATE_SLACK = 1e-12
#: x strips of the bound table (pruning only; any value stays exact)
_X_STRIPS = 16


@njit(cache=True, nogil=True)
def _overlap(y, low, high, half):
    """Overlap length of [y − half, y + half] with [low, high]."""
    return max(min(y + half, high) - max(y - half, low), 0.0)


@njit(cache=True, nogil=True)
def _chain(eta, d, w, x, chain, height):
    """Upper hull chain of the points (η_j, w_j + x·d_j) (η sorted increasing) into ``chain``
    (their heights into ``height``); returns its length. Collinear points are left out."""
    size = eta.size
    for j in range(size):
        height[j] = w[j] + x * d[j]
    h = 0
    for j in range(size):  # monotone chain: pop while the last turn is not a right turn
        while h >= 2:
            a, b = chain[h - 2], chain[h - 1]
            cross = ((eta[b] - eta[a]) * (height[j] - height[a])
                     - (height[b] - height[a]) * (eta[j] - eta[a]))
            if cross < 0.0:
                break
            h -= 1
        chain[h] = j
        h += 1
    return h


@njit(cache=True, nogil=True)
def _certify(eta, d, x, chain, height):
    """The largest x' ≥ x up to which the chain built at x (``height`` its points' heights
    then, ``d`` their velocities) stays the upper hull: the first failure of a certificate."""
    valid = np.inf
    s = 0  # chain[s] <= j < chain[s + 1]; chain[0] = 0 and chain[h - 1] = size - 1
    for j in range(1, eta.size - 1):
        if chain[s + 1] == j:  # a hull vertex: it must stay above its neighbours' segment
            s += 1
            a, c, sign = chain[s - 1], chain[s + 1], 1.0
        else:  # hidden under the edge chain[s]–chain[s + 1]: it must stay below it
            a, c, sign = chain[s], chain[s + 1], -1.0
        t = (eta[j] - eta[a]) / (eta[c] - eta[a])
        margin = sign * (height[j] - (height[a] + (height[c] - height[a]) * t))
        rate = sign * (d[j] - (d[a] + (d[c] - d[a]) * t))
        slack = _RATE_SLACK * (abs(d[j]) + abs(d[a]) + abs(d[c]))
        if rate < -slack:
            valid = min(valid, x + max(margin, 0.0) / -rate)
    return valid


@njit(cache=True, nogil=True)
def _sweep_batch(lines, ry0, ry1, half_h, k, xp, xsign, xowner, xs, xbound, best):
    """Sweep one batch of horizontal lines (sorted ``lines``) over the x ramp points ``xp``
    (sorted, with signs and owners) and the candidate centres ``xs``, querying those whose
    ``xbound`` (≥ S there) beats the best so far; returns (best value, x, y, extreme-point
    queries, hull rebuilds) — x, y are NaN when nothing beat ``best``."""
    n, size = k.size, lines.size
    y_lo = lines[0]
    eta = lines - y_lo
    span = eta[size - 1]
    slope_a, slope_b = np.zeros(n), np.zeros(n)
    local = np.full(n, -1)
    count = 0
    for i in range(n):
        q = (ry0[i] - half_h, ry0[i] + half_h, ry1[i] - half_h, ry1[i] + half_h)
        inside = False
        for r in q:
            if lines[0] < r < lines[size - 1]:
                inside = True
        if inside:
            local[i] = count
            count += 1
        else:  # affine on the batch: oy_i(η) = a + b·η
            low = _overlap(lines[0], ry0[i], ry1[i], half_h)
            slope_a[i] = low
            if span > 0.0:
                slope_b[i] = (_overlap(lines[size - 1], ry0[i], ry1[i], half_h) - low) / span
    oy = np.empty((count, size))
    first, last = np.empty(count, np.int64), np.empty(count, np.int64)  # where oy_i > 0
    for i in range(n):
        if local[i] >= 0:
            row = local[i]
            first[row] = np.searchsorted(lines, ry0[i] - half_h, side="right")
            last[row] = np.searchsorted(lines, ry1[i] + half_h, side="left")
            for j in range(size):
                oy[row, j] = _overlap(lines[j], ry0[i], ry1[i], half_h)
    d, w = np.zeros(size), np.zeros(size)
    chain, height = np.empty(size, np.int64), np.empty(size)
    p1 = p0 = q1 = q0 = 0.0
    p, h, built, valid, dirty = 0, 0, 0.0, np.inf, True
    certified = False  # certificates are only worked out when the chain is to be reused
    best_x, best_y, queries, rebuilds = np.nan, np.nan, 0, 0
    stop = xs.size  # past the last query that can win the sweep has nothing left to do
    while stop > 0 and xbound[stop - 1] <= best:
        stop -= 1
    for t in range(stop):
        x = xs[t]
        while p < xp.size and xp[p] <= x:
            i = xowner[p]
            weight, point = k[i] * xsign[p], xp[p]
            if local[i] >= 0:
                row = local[i]
                for j in range(first[row], last[row]):
                    d[j] += weight * oy[row, j]
                    w[j] -= weight * point * oy[row, j]
                dirty = True
            elif slope_a[i] != 0.0 or slope_b[i] != 0.0:
                wa, wb = weight * slope_a[i], weight * slope_b[i]
                p1 += wa
                p0 += wa * point
                q1 += wb
                q0 += wb * point
            p += 1
        if xbound[t] <= best:
            continue
        if not (dirty or certified):
            valid, certified = _certify(eta, d, built, chain[:h], height), True
        if dirty or x > valid:
            h, built, dirty, certified = _chain(eta, d, w, x, chain, height), x, False, False
            rebuilds += 1
        u = x * q1 - q0
        lo, hi = 0, h - 1
        while lo < hi:  # the values along a concave chain are unimodal
            mid = (lo + hi) // 2
            a, b = chain[mid], chain[mid + 1]
            if u * eta[b] + w[b] + x * d[b] > u * eta[a] + w[a] + x * d[a]:
                lo = mid + 1
            else:
                hi = mid
        j = chain[lo]
        value = x * p1 - p0 + u * eta[j] + w[j] + x * d[j]
        queries += 1
        if value > best:
            best, best_x, best_y = value, x, lines[j]
    return best, best_x, best_y, queries, rebuilds


def _level(requests, camera, z, k, batch, prune):
    """One zoom level's sweep input (coordinates relative to the range's low corner): the
    candidate x̃'s, the batches of candidate ỹ's and the live requests' ramp points; with
    prune, ``bound`` ≥ S on each batch (`plateau_bounds.cell_bounds` on one x strip)."""
    origin_x, origin_y = camera.pan[0], camera.tilt[0]
    live = np.flatnonzero(k > 0)
    xs, ys = candidate_axes(requests, camera, z)
    xs, ys = xs - origin_x, ys - origin_y
    half_w, half_h = 0.5 * camera.aspect[0] * z, 0.5 * camera.aspect[1] * z
    rx0, rx1 = requests.x0[live] - origin_x, requests.x1[live] - origin_x
    ry0, ry1 = requests.y0[live] - origin_y, requests.y1[live] - origin_y
    size = int(batch) if batch is not None else math.isqrt(ys.size - 1) + 1
    starts = np.arange(0, ys.size, size)
    ends = np.minimum(starts + size, ys.size)
    level = dict(z=float(z), xs=xs, ys=ys, starts=starts, ends=ends, rx0=rx0, rx1=rx1,
                 half_w=half_w, ry0=ry0, ry1=ry1, half_h=half_h, k=k[live],
                 ramps=ramp_points(rx0, rx1, half_w))
    if prune:
        level["bound"] = cell_bounds(xs[:1], xs[-1:], *_cell_inputs(level))[0]
    return level


def _cell_inputs(level):
    """Everything of `plateau_bounds.cell_bounds` but the x strips: requests and batch strips."""
    return (level["rx0"], level["rx1"], level["half_w"], level["ys"][level["starts"]],
            level["ys"][level["ends"] - 1], level["ry0"], level["ry1"], level["half_h"],
            level["k"])


def fixed_size(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
               weights: np.ndarray | None = None, batch: int | None = None,
               prune: bool = True) -> Solution:
    """Exact best frame for a camera with zoom levels by the batched sweep of 002 §4.

    batch: lines per batch (default ⌈√(number of candidate ỹ)⌉, the paper's k = ⌈√n⌉).
    prune: visit levels in decreasing bound and, in a level, batches in decreasing bound
    (`plateau_bounds.cell_bounds` on ≤ 16 x strips × the batches); skip those, and the queries of x
    strips, that cannot beat the best value found — exact either way; False sweeps every
    batch of every level, as 002 does.
    ``evaluations`` counts the extreme-point queries (candidate x̃ × batches × levels).
    """
    if not camera.discrete:
        raise StudyError("fixed-size needs zoom_levels (one fixed frame size per level); for a "
                         "continuous zoom range use bvc, vc-ic or vc-ic-ds", field="camera.zoom")
    b = check_metric(metric, b)
    if metric == "iou":
        raise StudyError("iou is not bilinear on the cells of the arrangement, which the 002 §4 "
                         "sweep needs; use corners or brute-corners", field="metric")
    if batch is not None and (int(batch) != batch or batch < 1):
        raise StudyError(f"must be an integer >= 1, got {batch}", field="batch")
    coefficient, z_eff, b_eff = resolution_form(requests, metric, b, weights, camera.aspect)
    levels = []
    for z in camera.zoom_levels:
        interrupt.check()
        k = coefficient * discount(z_eff, np.float64(z), b_eff)
        levels.append(_level(requests, camera, z, k, batch, prune))
    if prune:
        levels.sort(key=lambda level: -level["bound"].max())
    best, best_frame, evaluations = -np.inf, None, 0
    for level in levels:
        xbound = np.full(level["xs"].size, np.inf)
        order = range(level["starts"].size)
        if prune:
            if level["bound"].max() <= best:
                break
            # only now the finer table: x strips × batches, for this level that can still win
            strip, x_lo, x_hi = strips(level["xs"], _X_STRIPS)
            cell = cell_bounds(x_lo, x_hi, *_cell_inputs(level))
            bounds = cell.max(axis=0)
            order = np.argsort(-bounds, kind="stable")
        for q in order:
            interrupt.check()
            if prune:
                if bounds[q] <= best:
                    break
                xbound = cell[strip, q]
            lines = level["ys"][level["starts"][q]:level["ends"][q]]
            found, x, y, queries, _ = _sweep_batch(
                lines, level["ry0"], level["ry1"], level["half_h"], level["k"],
                *level["ramps"], level["xs"], xbound, best)
            evaluations += queries
            if found > best:
                best, best_frame = found, (x + camera.pan[0], y + camera.tilt[0], level["z"])
    frame = camera.clip(best_frame)  # only rounding can move it
    value = float(total(requests, [frame], metric, b, weights, camera.aspect)[0])
    return Solution(Frame(*frame), value, 0.0, evaluations)


METHODS = {"fixed-size": fixed_size}
