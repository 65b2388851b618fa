"""Exact frame selection with continuous zoom: BVC, VC-IC and VC-IC-DS (000 §4.4.3).

Problem: maximise s(x, y, z) = Σ_i w_i s_i over the reachable box of centres and a zoom range
[z_min, z_max]. For the optimal z* the best centre is at a candidate of the virtual-corner
lemma (000 Lemma 5, range boundary added — `_plateau`): on x the frame's left edge on a
request's left edge, its right edge on a request's right edge, or its centre on a pan bound;
on y likewise. Each choice of x anchor × y anchor is a family of frames parameterised by z
alone (the seed's "virtual corner", with the frame grown from it), so the 3-D problem becomes
(2n + 2)² 1-D problems in z. Along a family s(z) is smooth between O(n) critical z values
(z = z_i, and where a moving frame edge crosses a request edge) and on each segment it is
z^(−b)(g0 + g1 z + g2 z²) + g3 + g4 z + g5 z² (000 Lemma 8): its maximum is at a segment end
or at a real root of z^(b+1) s'(z), a polynomial of degree b + 2 for an integer b.

- ``bvc``: coefficients recomputed from all n requests on each segment — O(n⁴) (Theorem 7);
- ``vc-ic``: critical values sorted per family, coefficients updated by the one request each
  event belongs to — O(n³ log n) (Theorem 8);
- ``vc-ic-ds``: as vc-ic without the per-family sort — O(n³) (Theorem 9). The seed keeps the
  order by a diagonal sweep over the virtual corners; here it comes from the observation that
  a frame edge moving along a family meets the requests' edges in their sorted order, so the
  critical values are merged from edge lists sorted once, in O(n) per family.

All three return the same optimum (they differ in work only). ``prune=True`` (default) visits
the families in decreasing order of an upper bound (frames of a family are nested, so the
largest frame with the smallest discount bounds it) and stops when no family can win; with
``prune=False`` every family is swept, the seed's setting. Either way a segment whose
coefficient-wise upper bound cannot beat the best value skips its root finding (found by
bisection on monotone pieces, `_zoom_kernel._real_roots`). Exact up to rounding for metrics iom
(b = 2), giom and crr with an integer b ≥ 1 or b = inf; the reachable range is respected on
every family. The sweep is compiled with numba (`_zoom_kernel`).
"""

from __future__ import annotations

import math

import numpy as np

from camplan import interrupt
from camplan.errors import StudyError
from camplan.frames._zoom_kernel import family_bounds, sweep_families
from camplan.frames.metrics import resolution_form, total
from camplan.frames.model import Camera, Requests, Solution

__all__ = ["METHODS", "bvc", "vc_ic", "vc_ic_ds"]

#: Families swept per compiled call; Ctrl-C (`camplan.interrupt`) is honoured between calls.
_FAMILIES_PER_CHUNK = 2048


def _anchors(low, high, bounds, size):
    """Anchors (e, s0, s1) of one axis: frame edges X0 = e + s0·z, X1 = e + s1·z."""
    lows, highs = np.unique(low), np.unique(high)
    centres = np.unique(np.asarray(bounds, dtype=float))
    e = np.concatenate([lows, highs, centres])
    s0 = np.concatenate([np.zeros(lows.size), np.full(highs.size, -size),
                         np.full(centres.size, -0.5 * size)])
    s1 = np.concatenate([np.full(lows.size, size), np.zeros(highs.size),
                         np.full(centres.size, 0.5 * size)])
    return e, s0, s1


def _sorted_edges(low, high):
    edges = np.concatenate([low, high])
    owner = np.concatenate([np.arange(low.size), np.arange(high.size)])
    order = np.argsort(edges, kind="stable")
    return edges[order], owner[order].astype(np.int64)


def _solve(mode: int, requests: Requests, camera: Camera, metric: str, b: float,
           weights, prune: bool) -> Solution:
    if camera.discrete:
        raise StudyError("this algorithm needs a continuous zoom range; for zoom_levels use "
                         "corners", field="camera.zoom_levels")
    k, z_eff, b_eff = resolution_form(requests, metric, b, weights, camera.aspect)
    if not (math.isinf(b_eff) or (b_eff >= 1 and float(b_eff).is_integer())):
        raise StudyError(f"the continuous-zoom exact algorithms need an integer b >= 1 or "
                         f"inf, got {b_eff}", field="b")
    ox, oy = camera.pan[0], camera.tilt[0]  # work relative to the range's corner
    rx0, rx1 = requests.x0 - ox, requests.x1 - ox
    ry0, ry1 = requests.y0 - oy, requests.y1 - oy
    pan = np.array(camera.pan) - ox
    tilt = np.array(camera.tilt) - oy
    xa = _anchors(rx0, rx1, pan, camera.aspect[0])
    ya = _anchors(ry0, ry1, tilt, camera.aspect[1])
    xe, xo = _sorted_edges(rx0, rx1)
    ye, yo = _sorted_edges(ry0, ry1)
    zo = np.argsort(z_eff, kind="stable").astype(np.int64)
    b_inf = math.isinf(b_eff)
    b_value = 1.0 if b_inf else float(b_eff)
    geometry = (*xa, *ya, rx0, rx1, ry0, ry1, k, z_eff, b_value, b_inf)
    lows, highs, bounds = family_bounds(bool(prune), *geometry, pan, tilt, *camera.zoom)
    order = np.argsort(-bounds, kind="stable")
    best, best_frame, evaluations = -np.inf, None, 0
    for start in range(0, order.size, _FAMILIES_PER_CHUNK):
        interrupt.check()
        chunk = order[start:start + _FAMILIES_PER_CHUNK]
        if bounds[chunk[0]] <= best:
            break
        value, x, y, z, count = sweep_families(mode, bool(prune), chunk, lows, highs, bounds,
                                               *geometry, xe, xo, ye, yo, z_eff[zo], zo, best)
        evaluations += count
        if value > best:
            best, best_frame = value, (x + ox, y + oy, z)
    frame = camera.clip(best_frame)  # only rounding can move it
    value = float(total(requests, [frame], metric, b, weights, camera.aspect)[0])
    return Solution(frame, value, 0.0, int(evaluations))


def bvc(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
        weights: np.ndarray | None = None, prune: bool = True) -> Solution:
    """Basic virtual corner algorithm (000 §4.4.3, Theorem 7): exact, O(n⁴)."""
    return _solve(0, requests, camera, metric, b, weights, prune)


def vc_ic(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
          weights: np.ndarray | None = None, prune: bool = True) -> Solution:
    """Virtual corners with incremental computing (000 Theorem 8): exact, O(n³ log n)."""
    return _solve(1, requests, camera, metric, b, weights, prune)


def vc_ic_ds(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
             weights: np.ndarray | None = None, prune: bool = True) -> Solution:
    """VC-IC without per-family sorting (000 Theorem 9's O(n³); see the module docstring)."""
    return _solve(2, requests, camera, metric, b, weights, prune)


METHODS = {"bvc": bvc, "vc-ic": vc_ic, "vc-ic-ds": vc_ic_ds}
