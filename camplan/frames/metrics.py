"""Satisfaction metrics s_i(r_i, c) of requests r_i for candidate frames c, vectorised.

Notation: r_i a request rectangle with desired size z_i and utility u_i; c = (x, y, z) a frame
of width aspect[0]·z and height aspect[1]·z; A(·) an area. All four metrics lie in [0, 1]
(CRR in [0, u_i]):

- ``iou``  Intersection over union (001 §3.3.3):  A(r∩c) / A(r∪c).
- ``iom``  Intersection over maximum (001 §3.2):  A(r∩c) / max(A(c), A(r)).
  For a frame-shaped request this equals A(r∩c)/A(r) · min((z_i/z)², 1) (001 §3.2); for any
  rectangle it equals GIOM with b = 2 and z_i replaced by the area-equivalent size
  sqrt(A(r) / (aspect[0]·aspect[1])) — `resolution_form` uses exactly that identity.
- ``giom`` Generalised IOM (001 eq. 1; 000 eq. 3.1 is b = 1):
  A(r∩c)/A(r) · min((z_i/z)^b, 1).
- ``crr``  Coverage-resolution ratio (000 eq. 4.1):  u_i · A(r∩c)/A(r) · min((z_i/z)^b, 1).
  ``b = inf`` is the seed's "no image below the requested resolution" case (000 Fig. 4.3b).

Total satisfaction (000 eqs. 2.1, 2.2 and 4.2): s(c) = Σ_i w_i s_i(r_i, c), weights w_i ≥ 0
(default 1; the temporal model of 000 §2.6.2 passes α_i(t)).
"""

from __future__ import annotations

import math

import numpy as np

from camplan.errors import StudyError
from camplan.frames.model import Requests

__all__ = [
    "METRICS",
    "check_metric",
    "check_weights",
    "discount",
    "overlap_areas",
    "resolution_form",
    "satisfaction",
    "total",
]

METRICS = ("iou", "iom", "giom", "crr")

#: Upper bound on F·n entries of one dense block in `total` (memory stays ~ 50 MB).
_BLOCK = 1 << 21


def check_metric(metric: str, b: float) -> float:
    """Validate the metric name and the exponent b (> 0, or inf); return b as a float."""
    if metric not in METRICS:
        raise StudyError(f"unknown metric {metric!r} (expected one of {', '.join(METRICS)})",
                         field="metric")
    try:
        b = float(b)
    except (TypeError, ValueError):
        raise StudyError(f"must be a number, got {b!r}", field="b") from None
    if not b > 0:  # also rejects NaN
        raise StudyError(f"must be > 0 (or inf), got {b}", field="b")
    return b


def check_weights(weights, n: int) -> np.ndarray:
    """Weights as a float array of shape (n,), finite and ≥ 0 (default: ones)."""
    if weights is None:
        return np.ones(n)
    array = np.asarray(weights, dtype=float).ravel()
    if array.size != n:
        raise StudyError(f"has {array.size} values, expected one per request ({n})",
                         field="weights")
    bad = np.flatnonzero(~np.isfinite(array) | (array < 0))
    if bad.size:
        raise StudyError(f"must be finite and >= 0, got {array[bad[0]]}",
                         field=f"weights[{bad[0]}]")
    return array


def _frames(frames) -> np.ndarray:
    array = np.asarray(frames, dtype=float)
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != 3:
        raise StudyError(f"must be an (F, 3) array of (x, y, z), got shape {array.shape}",
                         field="frames")
    return array


def overlap_areas(requests: Requests, frames, aspect=(4.0, 3.0)) -> np.ndarray:
    """A(r_i ∩ c_f) for frames (F, 3) → array (F, n)."""
    frames = _frames(frames)
    x, y, z = frames[:, 0:1], frames[:, 1:2], frames[:, 2:3]
    half_w, half_h = 0.5 * aspect[0] * z, 0.5 * aspect[1] * z
    wx = np.minimum(x + half_w, requests.x1) - np.maximum(x - half_w, requests.x0)
    wy = np.minimum(y + half_h, requests.y1) - np.maximum(y - half_h, requests.y0)
    return np.maximum(wx, 0.0) * np.maximum(wy, 0.0)


def discount(z_request: np.ndarray, z_frame: np.ndarray, b: float) -> np.ndarray:
    """min((z_i / z)^b, 1); for b = inf, 1 where z ≤ z_i and 0 elsewhere."""
    ratio = z_request / z_frame
    if math.isinf(b):
        return (ratio >= 1.0).astype(float)
    return np.minimum(ratio, 1.0) ** b


def resolution_form(requests: Requests, metric: str, b: float, weights=None,
                    aspect=(4.0, 3.0)) -> tuple[np.ndarray, np.ndarray, float]:
    """``(k, z_eff, b_eff)`` with w_i s_i(c) = k_i · A(r_i ∩ c) · min((z_eff_i / z)^b_eff, 1).

    The form every exact algorithm exploits (for a fixed z the total is a weighted sum of
    overlap areas — the plateaus of 001 §3.3). Defined for iom, giom and crr; IoU is not of
    this form (its denominator depends on the overlap) and raises.
    """
    b = check_metric(metric, b)
    w = check_weights(weights, len(requests))
    area = requests.area
    if metric == "iou":
        raise StudyError("iou is not a coverage-resolution product; this algorithm needs "
                         "iom, giom or crr", field="metric")
    if metric == "iom":
        return w / area, np.sqrt(area / (aspect[0] * aspect[1])), 2.0
    k = w / area * (requests.u if metric == "crr" else 1.0)
    return k, requests.z.copy(), b


def satisfaction(requests: Requests, frames, metric: str = "giom", b: float = 1.0,
                 aspect=(4.0, 3.0)) -> np.ndarray:
    """s_i(r_i, c_f) for frames (F, 3) → array (F, n) in [0, 1] (CRR: in [0, u_i])."""
    b = check_metric(metric, b)
    frames = _frames(frames)
    inter = overlap_areas(requests, frames, aspect)
    area_r = requests.area
    area_c = aspect[0] * aspect[1] * frames[:, 2:3] ** 2
    if metric == "iou":
        return inter / (area_r + area_c - inter)
    if metric == "iom":
        return inter / np.maximum(area_c, area_r)
    s = inter / area_r * discount(requests.z, frames[:, 2:3], b)
    return s * requests.u if metric == "crr" else s


def total(requests: Requests, frames, metric: str = "giom", b: float = 1.0, weights=None,
          aspect=(4.0, 3.0)) -> np.ndarray:
    """s(c_f) = Σ_i w_i s_i(r_i, c_f) for frames (F, 3) → array (F,), in bounded blocks."""
    frames = _frames(frames)
    w = check_weights(weights, len(requests))
    rows = max(1, _BLOCK // len(requests))
    out = np.empty(len(frames))
    for start in range(0, len(frames), rows):
        block = frames[start:start + rows]
        out[start:start + rows] = satisfaction(requests, block, metric, b, aspect) @ w
    return out
