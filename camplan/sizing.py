"""Size estimates before any work: how many candidates, target samples and pairs a study
asks for, what the matrix costs in bytes and seconds — and a refusal over the limits.

Everything here is arithmetic on the validated spec and the floor plan (areas, wall lengths,
counts), in floating point so absurd inputs (a 1e12 m room, 1e-4 m spacing, 1e8 orientations)
give a large number instead of an allocation. Counts are upper bounds: positions later found
inside obstacles or doorways are not subtracted.

Limits (the CLI's ``--max-pairs`` / ``--max-memory`` override them):

- `DEFAULT_MAX_PAIRS` candidate × target-sample pairs (the build's work; also the
  Monte-Carlo work, samples × cameras);
- `DEFAULT_MAX_MEMORY` bytes of estimated matrix memory.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np

from camplan.errors import SizeError

#: Largest number of candidate × target pairs built (or Monte-Carlo sample × camera pairs).
DEFAULT_MAX_PAIRS = 1_000_000_000
#: Largest estimated memory of the matrix and its problem copy, bytes (4 GiB).
DEFAULT_MAX_MEMORY = 4 * 1024**3
#: Build throughput assumed for the time estimate, pairs per second (measured on room10 and
#: lab on one core of a loaded 2-core machine: 4–6 million).
PAIRS_PER_SECOND = 4e6
#: Monte-Carlo throughput assumed for the time estimate, sample × camera pairs per second.
MONTE_CARLO_PER_SECOND = 1.5e6
#: Fraction of pairs assumed visible for the memory estimate (bundled studies: 9–12 %).
ASSUMED_DENSITY = 0.25
#: Bytes per nonzero: float32 value + int32 index in the matrix, float64 + int32 in the
#: problem built from it.
BYTES_PER_NONZERO = 20
#: Bytes per candidate and per target sample (their tables).
BYTES_PER_ROW = 64


@dataclass(frozen=True)
class SizeEstimate:
    """Upper-bound sizes of a study (floats: they may be astronomically large)."""

    candidates: float
    target_positions: float
    targets: float
    pairs: float
    matrix_bytes: float
    seconds: float

    def as_dict(self) -> dict:
        return {key: (int(value) if value < 2**62 else float(value))
                for key, value in asdict(self).items()}

    def rows(self) -> list[tuple[str, str]]:
        """(quantity, value) rows for a table."""
        return [("candidates × target samples",
                 f"{_count(self.candidates)} × {_count(self.targets)}"),
                ("pairs", _count(self.pairs)), ("matrix memory", _bytes(self.matrix_bytes)),
                ("build time", _seconds(self.seconds))]

    def describe(self) -> str:
        """One line: candidates × targets, pairs, bytes and seconds."""
        return (f"{_count(self.candidates)} candidates × {_count(self.targets)} target samples"
                f" = {_count(self.pairs)} pairs; matrix ≈ {_bytes(self.matrix_bytes)}, "
                f"build ≈ {_seconds(self.seconds)}")


def _count(value: float) -> str:
    return f"{int(value):,}" if value < 1e12 else f"{value:.3g}"


def _bytes(value: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if value >= size:
            return f"{value / size:.3g} {unit}"
    return f"{value:.0f} B"


def _seconds(value: float) -> str:
    if value < 60:
        return f"{value:.2g} s"
    if value < 3 * 3600:
        return f"{value / 60:.3g} min"
    return f"{value / 3600:.3g} h"


def _ring_lengths(coords) -> np.ndarray:
    ring = np.asarray(coords, dtype=float)
    return np.hypot(*np.diff(ring, axis=0).T)


def _mount_positions(mount, environment) -> float:
    if mount.kind == "points":
        return float(len(mount.points))
    if mount.kind == "ceiling":
        xmin, ymin, xmax, ymax = environment.bounds
        return (math.ceil((xmax - xmin) / mount.spacing + 1)
                * math.ceil((ymax - ymin) / mount.spacing + 1))
    rings = []
    if mount.on in ("boundary", "all"):
        rings.append(environment.boundary.exterior.coords)
    if mount.on in ("obstacles", "all"):
        rings += [o.footprint.exterior.coords for o in environment.obstacles]
    return float(sum(np.maximum(1.0, np.round(_ring_lengths(r) / mount.spacing)).sum()
                     for r in rings))


def _occluder_windows(targets) -> float:
    if targets.occlusion is None:
        return 1.0
    step = targets.occlusion.beta_m - targets.occlusion.beta_deg
    if targets.angle_of_view_deg >= 360:
        return math.ceil(360 / step)
    return math.ceil(max(targets.angle_of_view_deg - targets.occlusion.beta_m, 0) / step) + 1


def _path_length(path: list) -> float:
    """Length in metres of a polyline [[x, y], ...]."""
    return sum(math.dist(a, b) for a, b in itertools.pairwise(path))


def _target_positions(targets, environment) -> float:
    sampling = targets.sampling
    area = environment.boundary.area
    if sampling.method == "grid":
        total = area / sampling.spacing**2
    elif sampling.method == "trajectory":
        total = sum(_path_length(path) for path in sampling.paths) / sampling.spacing + 1
    else:
        total = float(sampling.count)
    for region in targets.regions:
        if region.spacing is not None:
            total += _polygon_area(region.polygon) / region.spacing**2
        elif region.count is not None:
            total += region.count
        elif sampling.method == "grid":
            total += region.density * _polygon_area(region.polygon) / sampling.spacing**2
        else:
            total += region.density * sampling.count * _polygon_area(region.polygon) / area
    return max(total, 1.0)


def _polygon_area(points) -> float:
    xy = np.asarray(points, dtype=float)
    x, y = xy[:, 0], xy[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)


def estimate_study(spec, environment) -> SizeEstimate:
    """Upper bounds on the sizes of a study, from its validated spec (`StudySpec`) and its
    `Environment` (only areas and wall lengths are used), before anything is generated."""
    n_types = len(spec.camera_types)
    candidates = 0.0
    for mount in spec.mounts:
        yaws = mount.yaw if isinstance(mount.yaw, int) else len(mount.yaw)
        types = n_types if mount.camera_types is None else len(mount.camera_types)
        candidates += _mount_positions(mount, environment) * yaws * len(mount.pitch_deg) * types
    positions = _target_positions(spec.targets, environment)
    targets = positions * spec.targets.orientations * _occluder_windows(spec.targets)
    pairs = candidates * targets
    matrix_bytes = (pairs * ASSUMED_DENSITY * BYTES_PER_NONZERO
                    + (candidates + targets) * BYTES_PER_ROW)
    return SizeEstimate(candidates, positions, targets, pairs, matrix_bytes,
                        pairs / PAIRS_PER_SECOND)


def check_size(estimate: SizeEstimate, max_pairs: float = DEFAULT_MAX_PAIRS,
               max_memory: float = DEFAULT_MAX_MEMORY, path: str | None = None) -> None:
    """Raise `SizeError` when ``estimate`` is over a limit, naming what helps."""
    if estimate.pairs > max_pairs:
        raise SizeError(f"{estimate.describe()} — over the limit of {_count(max_pairs)} pairs; "
                        f"use a coarser targets.sampling.spacing, fewer orientations, yaws or "
                        f"mounts, or raise --max-pairs", field="size", path=path)
    if estimate.matrix_bytes > max_memory:
        raise SizeError(f"{estimate.describe()} — over the memory limit of "
                        f"{_bytes(max_memory)}; use a coarser sampling or raise --max-memory",
                        field="size", path=path)


def check_monte_carlo(samples: int, cameras: int, max_pairs: float = DEFAULT_MAX_PAIRS,
                      option: str = "--samples") -> float:
    """Estimated seconds of a Monte-Carlo estimate; `SizeError` naming ``option`` when
    samples × cameras is over ``max_pairs``."""
    pairs = float(samples) * max(cameras, 1)
    if pairs > max_pairs:
        raise SizeError(f"{samples:,} samples × {cameras} cameras = {_count(pairs)} sample "
                        f"pairs ≈ {_seconds(pairs / MONTE_CARLO_PER_SECOND)} — over the limit "
                        f"of {_count(max_pairs)}; use fewer samples or raise --max-pairs",
                        field="", path=option)
    return pairs / MONTE_CARLO_PER_SECOND
