"""Target samples Λ_j: positions on the plane Γ × orientations × occluder starts (§3.3)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from camplan.environment import Environment
from camplan.errors import StudyError
from camplan.targets.spec import TargetSpec


def occluder_starts(angle_of_view: float, beta: float, beta_m: float) -> np.ndarray:
    """Starts β_s (radians, measured from the start of the angle of view) of the discretized
    occluders [β_s, β_s + β_m), spaced β_Δ = β_m − β apart.

    Any occluder [a, a + β) inside the angle of view [0, Θ) lies in one of them: window
    i = ⌊a / β_Δ⌋ starts at or before a and ends at iβ_Δ + β_m ≥ a + β. The last start is
    clipped to Θ − β_m so no window reaches past the angle of view; the clipped window still
    contains every occluder that starts after it. (The dissertation's count
    ⌈(π − β_m)/β_Δ⌉ misses that last window; its Fig. 3.5 shows three windows, as here.)
    For a full circle (Θ = 2π) the windows wrap around and ⌈2π / β_Δ⌉ of them suffice.
    """
    if not 0 < beta < beta_m:
        raise ValueError("need 0 < beta < beta_m")
    step = beta_m - beta
    if angle_of_view >= 2 * np.pi - 1e-12:
        return step * np.arange(int(np.ceil(2 * np.pi / step - 1e-9)))
    if beta_m >= angle_of_view:
        raise ValueError("beta_m must be smaller than the angle of view")
    last = int(np.ceil((angle_of_view - beta_m) / step - 1e-9))
    return np.minimum(step * np.arange(last + 1), angle_of_view - beta_m)


@dataclass
class TargetSamples:
    """Target samples, one row each (M rows), sorted by position.

    Attributes:
        position: (M, 3) target centres in metres (all at the plane height).
        theta: (M,) pose angle of v_P in radians.
        beta_start: (M,) occluder start in radians from the start of the angle of view;
            NaN when no mutual occlusion is modelled.
        weight: (M,) ρ_j, uniform 1 unless a prior sets them.
        position_index: (M,) index into ``positions`` (unique centres).
        region: (M,) index of the sampling region (-1: the base sampling).
        half_width: w in metres (the target edge is 2w).
        angle_of_view: Θ in radians.
        min_pixels: T, the projected length ‖l'‖ (pixels) must exceed it.
        occluder_width: β_m in radians (0 when no mutual occlusion is modelled).
        guaranteed_occluder: β in radians, the width the discretization guarantees.
    """

    position: np.ndarray
    theta: np.ndarray
    beta_start: np.ndarray
    weight: np.ndarray
    position_index: np.ndarray
    half_width: float
    angle_of_view: float = np.pi
    min_pixels: float = 0.0
    occluder_width: float = 0.0
    guaranteed_occluder: float = 0.0
    region: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        self.position = np.asarray(self.position, dtype=float).reshape(-1, 3)
        m = len(self.position)
        self.theta = np.asarray(self.theta, dtype=float).reshape(m)
        self.beta_start = np.asarray(self.beta_start, dtype=float).reshape(m)
        self.weight = np.asarray(self.weight, dtype=float).reshape(m)
        self.position_index = np.asarray(self.position_index, dtype=np.int64).reshape(m)
        self.region = (np.full(m, -1, dtype=np.int64) if self.region is None
                       else np.asarray(self.region, dtype=np.int64).reshape(m))
        if m and np.any(np.diff(self.position_index) < 0):
            raise ValueError("target samples must be sorted by position_index")

    def __len__(self) -> int:
        return len(self.position)

    @property
    def n_positions(self) -> int:
        return int(self.position_index.max()) + 1 if len(self) else 0

    @property
    def positions(self) -> np.ndarray:
        """(P, 3) unique target centres."""
        first = np.searchsorted(self.position_index, np.arange(self.n_positions))
        return self.position[first]

    @property
    def position_offsets(self) -> np.ndarray:
        """(P + 1,) CSR-style offsets: samples of position p are rows offsets[p]:offsets[p+1]."""
        return np.searchsorted(self.position_index, np.arange(self.n_positions + 1))

    @property
    def mutual_occlusion(self) -> bool:
        return self.occluder_width > 0

    @classmethod
    def product(
        cls,
        positions: np.ndarray,
        thetas: np.ndarray,
        beta_starts: np.ndarray | None,
        half_width: float,
        *,
        angle_of_view: float = np.pi,
        min_pixels: float = 0.0,
        occluder_width: float = 0.0,
        guaranteed_occluder: float = 0.0,
        region: np.ndarray | None = None,
    ) -> TargetSamples:
        """Every position (P, 3) × orientation (radians) × occluder start (radians or None)."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        thetas = np.asarray(thetas, dtype=float).ravel()
        starts = np.array([np.nan]) if beta_starts is None else np.asarray(beta_starts).ravel()
        p, o, b = (a.ravel() for a in np.meshgrid(np.arange(len(positions)), np.arange(
            len(thetas)), np.arange(len(starts)), indexing="ij"))
        region = np.full(len(positions), -1) if region is None else np.asarray(region)
        return cls(positions[p], thetas[o], starts[b], np.ones(p.size), p, half_width,
                   angle_of_view, min_pixels, occluder_width, guaranteed_occluder, region[p])


def _grid(region: Polygon, spacing: float, origin: tuple[float, float]) -> np.ndarray:
    xmin, ymin, xmax, ymax = region.bounds
    # Align to the environment's origin so a region grid nests inside the base grid.
    x0 = origin[0] + spacing / 2 + np.floor((xmin - origin[0]) / spacing) * spacing
    y0 = origin[1] + spacing / 2 + np.floor((ymin - origin[1]) / spacing) * spacing
    gx, gy = np.meshgrid(np.arange(x0, xmax, spacing), np.arange(y0, ymax, spacing),
                         indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def _sample_region(region: Polygon, free, method: str, spacing: float | None, count: int,
                   rng: np.random.Generator, origin) -> np.ndarray:
    """2D points in ``region`` where ``free(xy)`` holds, by one sampling method."""
    if region.is_empty:
        return np.zeros((0, 2))
    if method == "grid":
        xy = _grid(region, spacing, origin)
    elif method == "random":
        xmin, ymin, xmax, ymax = region.bounds
        chunks, have = [], 0
        for _ in range(200):  # rejection sampling in batches; 200 rounds bounds the work
            batch = rng.uniform([xmin, ymin], [xmax, ymax], size=(max(4 * count, 64), 2))
            batch = batch[shapely.contains_xy(region, batch[:, 0], batch[:, 1]) & free(batch)]
            chunks.append(batch)
            have += len(batch)
            if have >= count:
                break
        return np.concatenate(chunks)[:count]
    else:  # stratified / systematic: one point per cell of a grid with ~count cells
        cell = np.sqrt(region.area / count)
        centres = _grid(region, cell, origin)
        if method == "stratified":
            jitter = rng.uniform(-cell / 2, cell / 2, size=centres.shape)
        else:
            jitter = np.broadcast_to(rng.uniform(-cell / 2, cell / 2, size=2), centres.shape)
        xy = centres + jitter
    inside = shapely.contains_xy(region, xy[:, 0], xy[:, 1])
    xy = xy[inside]
    return xy[free(xy)]


def _along_paths(paths: list, spacing: float) -> np.ndarray:
    """(P, 2) points every ``spacing`` metres of arc length along each polyline, the first
    half a spacing from its start."""
    blocks = []
    for path in paths:
        line = LineString(path)
        distances = np.arange(spacing / 2, line.length, spacing)
        points = shapely.line_interpolate_point(line, distances)
        blocks.append(shapely.get_coordinates(points).reshape(-1, 2))
    return np.concatenate(blocks) if blocks else np.zeros((0, 2))


def sample_targets(spec: TargetSpec, environment: Environment) -> TargetSamples:
    """Sample the target space of a study: positions (base sampling outside the regions, each
    region with its own density), × ``orientations`` × occluder starts.

    Raises ``StudyError`` when no sample falls in free space.
    """
    sampling = spec.sampling
    origin = environment.bounds[:2]
    free_area = environment.boundary

    def free(xy: np.ndarray) -> np.ndarray:
        return environment.floor_free(xy, spec.height)

    if sampling.method == "trajectory":
        xy = _along_paths(sampling.paths, sampling.spacing)
        inside = shapely.contains_xy(free_area, xy[:, 0], xy[:, 1])
        xy = xy[inside][free(xy[inside])]
        if len(xy) == 0:
            raise StudyError("no point of the paths falls in free space",
                             field="targets.sampling.paths")
        return samples_at(spec, xy)
    regions = []
    for index, region in enumerate(spec.regions):
        where = f"targets.regions[{index}]"
        polygon = Polygon(region.polygon)
        if not polygon.is_valid or polygon.area <= 0:
            raise StudyError("invalid region polygon", field=f"{where}.polygon")
        if region.count is not None and sampling.method == "grid":
            raise StudyError("count applies to random, stratified and systematic sampling; "
                             "use spacing or density with grid sampling", field=f"{where}.count")
        if region.spacing is not None and sampling.method != "grid":
            raise StudyError(f"spacing applies to grid sampling; use count or density with "
                             f"{sampling.method} sampling", field=f"{where}.spacing")
        area = orient(polygon, 1.0).intersection(free_area)
        # an overlap belongs to the first region listed, so no spot is sampled twice
        regions.append(area.difference(shapely.union_all(regions)) if regions else area)
    outside = free_area.difference(shapely.union_all(regions)) if regions else free_area

    base_spacing, base_count = sampling.spacing, sampling.count or 0
    density = base_count / max(free_area.area, 1e-12)  # samples per m² for count methods
    rng = np.random.default_rng([sampling.seed, 0])
    base_count_outside = round(density * outside.area) if base_count else 0
    blocks = [_sample_region(outside, free, sampling.method, base_spacing,
                             max(base_count_outside, 1), rng, origin)]
    labels = [np.full(len(blocks[0]), -1)]
    for index, (polygon, region) in enumerate(zip(regions, spec.regions, strict=True)):
        rng = np.random.default_rng([sampling.seed, index + 1])
        spacing = region.spacing or (base_spacing / np.sqrt(region.density)
                                     if base_spacing else None)
        count = region.count or max(1, round(density * region.density * polygon.area))
        xy = _sample_region(polygon, free, sampling.method, spacing, count, rng, origin)
        blocks.append(xy)
        labels.append(np.full(len(xy), index))
    xy = np.concatenate(blocks)
    label = np.concatenate(labels)
    if len(xy) == 0:
        raise StudyError("no target sample falls in free space (check spacing/count and "
                         "obstacles)", field="targets.sampling")
    return samples_at(spec, xy, label)


def samples_at(spec: TargetSpec, xy: np.ndarray, region: np.ndarray | None = None
               ) -> TargetSamples:
    """Target samples of ``spec`` (orientations, occluder starts, size, threshold) at the
    given floor positions ``xy`` (P, 2) in metres, on the study's target plane."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    positions = np.column_stack([xy, np.full(len(xy), spec.height)])
    thetas = (np.radians(spec.orientation_offset_deg)
              + 2 * np.pi * np.arange(spec.orientations) / spec.orientations)
    angle_of_view = np.radians(spec.angle_of_view_deg)
    starts, beta_m, beta = None, 0.0, 0.0
    if spec.occlusion is not None:
        beta, beta_m = np.radians(spec.occlusion.beta_deg), np.radians(spec.occlusion.beta_m)
        starts = occluder_starts(angle_of_view, beta, beta_m)
    return TargetSamples.product(
        positions, np.mod(thetas, 2 * np.pi), starts, spec.size / 2,
        angle_of_view=angle_of_view, min_pixels=spec.threshold_pixels,
        occluder_width=beta_m, guaranteed_occluder=beta, region=region,
    )
