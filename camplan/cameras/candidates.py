"""Candidate camera poses Υ_i generated from mount rules (dissertation §3.3).

A candidate is a position, a yaw, a pitch and a camera type; several poses and types at one
position share a *location* id, so a problem can allow at most one camera per location.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon

from camplan.cameras.model import CameraType, camera_axes
from camplan.cameras.spec import MountSpec
from camplan.environment import Environment
from camplan.errors import StudyError


@dataclass
class CandidateTable:
    """Candidate cameras, one row each (N rows).

    Attributes:
        position: (N, 3) camera centres in metres.
        yaw, pitch: (N,) radians (pitch positive up).
        type: (N,) int index into ``camera_types``.
        location: (N,) int; candidates at the same position share a location id.
        mount: (N,) int index of the mount rule that produced the row (-1 when built by hand).
        camera_types: the camera models the ``type`` column refers to.
    """

    position: np.ndarray
    yaw: np.ndarray
    pitch: np.ndarray
    type: np.ndarray
    location: np.ndarray
    camera_types: list[CameraType]
    mount: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        self.position = np.asarray(self.position, dtype=float).reshape(-1, 3)
        n = len(self.position)
        self.yaw = np.asarray(self.yaw, dtype=float).reshape(n)
        self.pitch = np.asarray(self.pitch, dtype=float).reshape(n)
        self.type = np.asarray(self.type, dtype=np.int64).reshape(n)
        self.location = np.asarray(self.location, dtype=np.int64).reshape(n)
        self.mount = (np.full(n, -1, dtype=np.int64) if self.mount is None
                      else np.asarray(self.mount, dtype=np.int64).reshape(n))
        if n and (self.type.min() < 0 or self.type.max() >= len(self.camera_types)):
            raise ValueError("candidate type index out of range of camera_types")

    def __len__(self) -> int:
        return len(self.position)

    def _type_column(self, attribute: str) -> np.ndarray:
        values = np.array([getattr(t, attribute) for t in self.camera_types], dtype=float)
        return values[self.type]

    @property
    def fx(self) -> np.ndarray:
        """(N,) focal length in pixels along image x."""
        return self._type_column("fx")

    @property
    def fy(self) -> np.ndarray:
        return self._type_column("fy")

    @property
    def width(self) -> np.ndarray:
        return self._type_column("width")

    @property
    def height(self) -> np.ndarray:
        return self._type_column("height")

    @property
    def d_min(self) -> np.ndarray:
        return self._type_column("d_min")

    @property
    def d_max(self) -> np.ndarray:
        return self._type_column("d_max")

    @property
    def cost(self) -> np.ndarray:
        """(N,) cost of each candidate's camera type."""
        return self._type_column("cost")

    @property
    def type_names(self) -> list[str]:
        return [t.name for t in self.camera_types]

    @property
    def axis(self) -> np.ndarray:
        """(N, 3) unit optical axes."""
        return camera_axes(self.yaw, self.pitch)[0]

    def subset(self, rows: np.ndarray) -> CandidateTable:
        """The candidates at ``rows`` (an index array or boolean mask), ids kept."""
        return CandidateTable(self.position[rows], self.yaw[rows], self.pitch[rows],
                              self.type[rows], self.location[rows], self.camera_types,
                              self.mount[rows])

    def describe(self, index: int) -> str:
        """One line naming candidate ``index`` for reports and error messages."""
        x, y, z = self.position[index]
        return (f"#{index} {self.camera_types[self.type[index]].name} at ({x:.2f}, {y:.2f}, "
                f"{z:.2f}) yaw {np.degrees(self.yaw[index]):.1f}° "
                f"pitch {np.degrees(self.pitch[index]):.1f}°")


#: Metres off the surface at which a wall mount's position is tested for free space.
SURFACE_PROBE = 1e-6


def _edge_samples(ring: np.ndarray, spacing: float, inward_sign: float):
    """Points every ``spacing`` along each edge of a closed CCW ring (centred on the edge, so
    corners are avoided) with the unit normal pointing to the left × ``inward_sign``."""
    start, end = ring[:-1], ring[1:]
    vector = end - start
    length = np.hypot(vector[:, 0], vector[:, 1])
    keep = length > 1e-9
    start, vector, length = start[keep], vector[keep], length[keep]
    counts = np.maximum(1, np.round(length / spacing)).astype(int)
    edge = np.repeat(np.arange(len(length)), counts)
    rank = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    fraction = (rank + 0.5) / counts[edge]
    points = start[edge] + fraction[:, None] * vector[edge]
    normal = np.column_stack([-vector[:, 1], vector[:, 0]]) / length[:, None] * inward_sign
    return points, normal[edge]


def _wall_positions(spec: MountSpec, environment: Environment):
    rings = []
    if spec.on in ("boundary", "all"):
        rings.append((np.asarray(environment.boundary.exterior.coords), 1.0))
    if spec.on in ("obstacles", "all"):
        rings += [(np.asarray(o.footprint.exterior.coords), -1.0) for o in environment.obstacles]
    points, normals = [], []
    doors = shapely.union_all(environment.openings) if environment.openings else None
    for ring, sign in rings:
        p, n = _edge_samples(ring, spec.spacing, sign)
        if doors is not None:  # no wall to mount on in a doorway
            on_wall = shapely.distance(shapely.points(p), doors) > 1e-6
            p, n = p[on_wall], n[on_wall]
        points.append(p + spec.offset * n)
        normals.append(n)
    xy = np.concatenate(points) if points else np.zeros((0, 2))
    normal = np.concatenate(normals) if normals else np.zeros((0, 2))
    return np.column_stack([xy, np.full(len(xy), spec.height)]), np.arctan2(normal[:, 1],
                                                                            normal[:, 0])


def _ceiling_positions(spec: MountSpec, environment: Environment):
    height = environment.wall_height - spec.offset if spec.height is None else spec.height
    margin = spec.spacing / 2 if spec.margin is None else spec.margin
    region: Polygon = environment.boundary.buffer(-margin) if margin > 0 else environment.boundary
    xmin, ymin, xmax, ymax = environment.bounds
    xs = np.arange(xmin + spec.spacing / 2, xmax, spec.spacing)
    ys = np.arange(ymin + spec.spacing / 2, ymax, spec.spacing)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    xy = xy[shapely.intersects_xy(region, xy[:, 0], xy[:, 1])] if not region.is_empty else xy[:0]
    return np.column_stack([xy, np.full(len(xy), height)]), np.zeros(len(xy))


def _yaw_offsets(spec: MountSpec) -> np.ndarray:
    """Yaw samples in radians, relative to the reference direction."""
    if isinstance(spec.yaw, list):
        return np.radians(np.asarray(spec.yaw, dtype=float))
    span = np.radians(spec.yaw_span_deg)
    if np.isclose(spec.yaw_span_deg, 360.0):
        return span * np.arange(spec.yaw) / spec.yaw
    return -span / 2 + span * (np.arange(spec.yaw) + 0.5) / spec.yaw


def generate_candidates(
    mounts: list[MountSpec], camera_types: list[CameraType], environment: Environment
) -> CandidateTable:
    """All candidates of the mount rules, in order mount → position → yaw → pitch → type.

    Positions outside free space (inside an obstacle, outside the walls) are dropped. Raises
    ``StudyError`` for an unknown camera type or when no candidate is left.
    """
    names = {t.name: index for index, t in enumerate(camera_types)}
    if not camera_types:
        raise StudyError("at least one camera type is needed", field="camera_types")
    blocks = []
    for index, spec in enumerate(mounts):
        where = f"mounts[{index}]"
        chosen = list(names) if spec.camera_types is None else spec.camera_types
        unknown = [name for name in chosen if name not in names]
        if unknown:
            raise StudyError(f"unknown camera type {unknown[0]!r} (known: {', '.join(names)})",
                             field=f"{where}.camera_types")
        if spec.kind == "wall":
            positions, reference = _wall_positions(spec, environment)
        elif spec.kind == "ceiling":
            positions, reference = _ceiling_positions(spec, environment)
        else:
            positions = np.asarray(spec.points, dtype=float).reshape(-1, 3)
            reference = np.zeros(len(positions))
        # Free space is tested a hair off the surface along its normal (``reference`` is the
        # normal's angle here), so a camera mounted flush on a wall (offset 0) is kept.
        probe = np.zeros_like(positions)
        if spec.kind == "wall":
            probe[:, :2] = SURFACE_PROBE * np.column_stack([np.cos(reference),
                                                            np.sin(reference)])
        if spec.reference == "absolute":
            reference = np.zeros(len(positions))
        free = environment.contains(positions + probe)
        positions, reference = positions[free], reference[free]
        yaw_offsets = _yaw_offsets(spec)
        pitches = np.radians(np.asarray(spec.pitch_deg, dtype=float))
        type_ids = np.array([names[name] for name in chosen])
        # Cartesian product position × yaw × pitch × type, position varying slowest.
        p, y, t, c = np.meshgrid(np.arange(len(positions)), np.arange(len(yaw_offsets)),
                                 np.arange(len(pitches)), np.arange(len(type_ids)),
                                 indexing="ij")
        p, y, t, c = p.ravel(), y.ravel(), t.ravel(), c.ravel()
        yaw = np.mod(reference[p] + yaw_offsets[y], 2 * np.pi)
        blocks.append((positions[p], yaw, pitches[t], type_ids[c], np.full(p.size, index)))
    if not blocks or sum(len(b[0]) for b in blocks) == 0:
        raise StudyError("no candidate camera position lies in free space", field="mounts")
    position, yaw, pitch, type_, mount = (np.concatenate(column) for column in zip(*blocks,
                                                                                   strict=True))
    # Positions equal to the millimetre share one location id, across mounts too.
    _, location = np.unique(np.round(position, 3), axis=0, return_inverse=True)
    return CandidateTable(position, yaw, pitch, type_, location.ravel(), camera_types, mount)
