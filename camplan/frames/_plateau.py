"""Where the optimum of a sum of plateaus can be: the candidate frame centres, per zoom.

For a fixed size z the total satisfaction along x (y fixed) is a non-negative combination of
plateau functions (001 §3.3): trapezoids in x whose kinks are where a frame edge meets a
request edge. Kinks where the frame's left edge reaches a request's left edge, or its right
edge a request's right edge, are the concave ones (the plateau's top edges); everywhere else
the function is convex (linear pieces, or IoU's convex a/(K − a) of them), so on the reachable
interval the maximum is at a concave kink or at the range boundary. Taking that in x and in y
gives the seeds' virtual-corner / plateau-vertex lemma (001 Lemma 1, 000 Lemmas 5–6) with the
range boundary added, on (2n + 2)² candidates instead of (4n)².
"""

from __future__ import annotations

import numpy as np

from camplan.frames.model import Camera, Requests


def centre_candidates(low: np.ndarray, high: np.ndarray, half: float,
                      bounds: tuple[float, float]) -> np.ndarray:
    """Sorted unique reachable centres on one axis for a frame of half-extent ``half``.

    ``low``/``high`` are the requests' edges (n,) on that axis; the candidates are
    ``low + half`` (frame's low edge on a request's low edge), ``high − half`` and the two
    range bounds, kept where they lie in ``bounds``.
    """
    values = np.concatenate([low + half, high - half, np.asarray(bounds, dtype=float)])
    inside = values[(values >= bounds[0]) & (values <= bounds[1])]
    return np.unique(inside)


def candidate_axes(requests: Requests, camera: Camera, z: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Candidate centre x's and y's (each sorted, ≤ 2n + 2) for frames of size z."""
    xs = centre_candidates(requests.x0, requests.x1, 0.5 * camera.aspect[0] * z, camera.pan)
    ys = centre_candidates(requests.y0, requests.y1, 0.5 * camera.aspect[1] * z, camera.tilt)
    return xs, ys


def zoom_values(camera: Camera, nz: int) -> np.ndarray:
    """The camera's zoom levels, or ``nz`` evenly spaced sizes over its continuous range."""
    if camera.discrete:
        return np.asarray(camera.zoom_levels, dtype=float)
    return np.linspace(camera.zoom[0], camera.zoom[1], max(int(nz), 1))
