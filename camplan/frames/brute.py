"""Brute-force frame selection: the references every faster algorithm is tested against.

``brute``: every frame of a regular pan × tilt grid (``nx`` × ``ny`` centres spanning the
reachable box) at every zoom level (or ``nz`` evenly spaced sizes of a continuous zoom range),
evaluated directly with `camplan.frames.metrics.total` — O(n·nx·ny·m) (001 §4.1.1). Exact on
its grid; no bound on the continuous optimum (guarantee 1.0).

``brute-corners``: every candidate centre of the virtual-corner lemma (`_plateau`; at most
(2n + 2)² per zoom) at every zoom level, evaluated directly — O(n³·m), the seeds' "brute force
approach" of 001 §4.2.2 / 000 §4.4.2. Exact for discrete zoom and every metric (the lemma holds
for IoU too, see `_plateau`); on a continuous range it searches ``nz`` sizes (guarantee 1.0).
"""

from __future__ import annotations

import numpy as np

from camplan import interrupt
from camplan.frames._plateau import candidate_axes, zoom_values
from camplan.frames.metrics import check_metric, check_weights, total
from camplan.frames.model import Camera, Frame, Requests, Solution

__all__ = ["METHODS", "best_of", "brute", "brute_corners"]

#: Candidate frames evaluated per call of `total` (bounds memory, lets Ctrl-C through).
_CHUNK = 4096


def best_of(requests: Requests, camera: Camera, frames: np.ndarray, metric: str, b: float,
            weights) -> tuple[Frame, float]:
    """The first best of ``frames`` (F, 3) and its total, evaluated in chunks."""
    best_value, best_frame = -np.inf, None
    for start in range(0, len(frames), _CHUNK):
        interrupt.check()
        block = frames[start:start + _CHUNK]
        values = total(requests, block, metric, b, weights, camera.aspect)
        j = int(np.argmax(values))
        if values[j] > best_value:
            best_value, best_frame = float(values[j]), Frame(*map(float, block[j]))
    return best_frame, best_value


def _mesh(xs: np.ndarray, ys: np.ndarray, z: float) -> np.ndarray:
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])


def grid_axes(camera: Camera, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """The pan and tilt grid ``brute`` and ``grid`` search: nx and ny evenly spaced centres."""
    if nx < 1 or ny < 1:
        raise ValueError(f"grid sizes must be >= 1, got nx={nx}, ny={ny}")
    return (np.linspace(camera.pan[0], camera.pan[1], int(nx)),
            np.linspace(camera.tilt[0], camera.tilt[1], int(ny)))


def brute(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
          weights: np.ndarray | None = None, nx: int = 101, ny: int = 101, nz: int = 41
          ) -> Solution:
    """Best frame of the nx × ny pan/tilt grid × zoom levels (or nz sizes), by evaluation."""
    b = check_metric(metric, b)
    weights = check_weights(weights, len(requests))
    xs, ys = grid_axes(camera, nx, ny)
    frames = np.concatenate([_mesh(xs, ys, z) for z in zoom_values(camera, nz)])
    frame, value = best_of(requests, camera, frames, metric, b, weights)
    return Solution(frame, value, 1.0, len(frames))


def brute_corners(requests: Requests, camera: Camera, *, metric: str = "giom", b: float = 1.0,
                  weights: np.ndarray | None = None, nz: int = 41) -> Solution:
    """Best frame among all virtual-corner candidates at every zoom level, by evaluation."""
    b = check_metric(metric, b)
    weights = check_weights(weights, len(requests))
    frames = np.concatenate([_mesh(*candidate_axes(requests, camera, z), z)
                             for z in zoom_values(camera, nz)])
    frame, value = best_of(requests, camera, frames, metric, b, weights)
    return Solution(frame, value, 0.0 if camera.discrete else 1.0, len(frames))


METHODS = {"brute": brute, "brute-corners": brute_corners}
