"""The seeds' random request generator: requests clustered around four "seeds of interest".

000 §3.3.5 and §4.5 (and 002 §5): first draw four seed points uniformly over the reachable
centre box, each with a random radius of interest; then every request picks a seed, puts its
centre uniformly in the disc of that radius around the seed, and draws its size. ``kind``
"frames" gives frame-shaped requests (000 §3.3.5: one random size z per request);
"rectangles" gives satellite requests (000 §4.5: random width, height and resolution).
Every random choice comes from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import numpy as np

from camplan.frames.model import Camera, Requests

__all__ = ["SEEDS_OF_INTEREST", "generate"]

SEEDS_OF_INTEREST = 4


def generate(n: int, camera: Camera, seed: int, *, kind: str = "frames",
             size: tuple[float, float] | None = None,
             radius: tuple[float, float] = (0.05, 0.2)) -> Requests:
    """n requests around four random seeds of interest.

    size: range of the request size z (default: half the smallest to the largest camera
    size); radius: range of the radii of interest as fractions of the centre box's diagonal.
    """
    if n < 1:
        raise ValueError(f"n: must be >= 1, got {n}")
    if kind not in ("frames", "rectangles"):
        raise ValueError(f"kind: 'frames' or 'rectangles', got {kind!r}")
    rng = np.random.default_rng(seed)
    z_min, z_max = camera.zoom_bounds
    low, high = size if size is not None else (0.5 * z_min, z_max)
    (x0, x1), (y0, y1) = camera.pan, camera.tilt
    diagonal = max(np.hypot(x1 - x0, y1 - y0), z_min)
    seeds = np.column_stack([rng.uniform(x0, x1, SEEDS_OF_INTEREST),
                             rng.uniform(y0, y1, SEEDS_OF_INTEREST)])
    radii = rng.uniform(*radius, SEEDS_OF_INTEREST) * diagonal
    owner = rng.integers(0, SEEDS_OF_INTEREST, n)
    angle, spread = rng.uniform(0.0, 2 * np.pi, n), np.sqrt(rng.uniform(0.0, 1.0, n))
    cx = seeds[owner, 0] + radii[owner] * spread * np.cos(angle)
    cy = seeds[owner, 1] + radii[owner] * spread * np.sin(angle)
    if kind == "frames":
        z = rng.uniform(low, high, n)
        return Requests.from_frames(np.column_stack([cx, cy, z]), aspect=camera.aspect)
    width = camera.aspect[0] * rng.uniform(low, high, n)
    height = camera.aspect[1] * rng.uniform(low, high, n)
    z = rng.uniform(low, high, n)
    return Requests(cx - width / 2, cy - height / 2, cx + width / 2, cy + height / 2, z)
