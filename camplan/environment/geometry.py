"""The 3D environment: walls, obstacle prisms and loaded meshes as one triangle mesh.

Frame: x, y on the floor plan and z up, all in metres; the floor is z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
import trimesh
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity

from camplan.environment.spec import EnvironmentSpec, MeshSpec, ObstacleSpec
from camplan.errors import StudyError

#: Thickness (metres) of the solid built outside the boundary to stand for the walls.
WALL_THICKNESS = 0.2
#: Vertical clearance (metres) above the floor where the floor-free test starts.
FLOOR_CLEARANCE = 0.01


def _valid_polygon(points: list, field_name: str) -> Polygon:
    polygon = Polygon(points)
    if not polygon.is_valid:
        raise StudyError(f"invalid polygon ({explain_validity(polygon)})", field=field_name)
    if polygon.area <= 0:
        raise StudyError("polygon has zero area", field=field_name)
    return orient(polygon, sign=1.0)


@dataclass(frozen=True)
class Obstacle:
    """A vertical prism: ``footprint`` from ``base`` to ``base + height`` (metres)."""

    footprint: Polygon
    base: float
    height: float
    name: str

    @property
    def top(self) -> float:
        return self.base + self.height

    def mesh(self) -> trimesh.Trimesh:
        prism = trimesh.creation.extrude_polygon(self.footprint, self.height)
        prism.apply_translation([0.0, 0.0, self.base])
        return prism


@dataclass
class Environment:
    """Boundary walls, obstacles and extra meshes of a study.

    Attributes:
        boundary: the floor plan's outer polygon (counter-clockwise), metres.
        wall_height: height of the boundary walls, metres.
        obstacles: the prisms of the study.
        extra_meshes: meshes loaded from files, already scaled to metres and placed.
        openings: doorways, segments on the boundary where the wall is left out.
        mesh: every surface merged into one ``trimesh.Trimesh`` (walls, prisms, extra meshes);
            the occlusion backends cast segments against it.
    """

    boundary: Polygon
    wall_height: float
    obstacles: list[Obstacle] = field(default_factory=list)
    extra_meshes: list[trimesh.Trimesh] = field(default_factory=list)
    openings: list[LineString] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.boundary = orient(self.boundary, sign=1.0)
        walls = self.boundary.buffer(WALL_THICKNESS, join_style="mitre").difference(self.boundary)
        for opening in self.openings:
            walls = walls.difference(opening.buffer(WALL_THICKNESS * 1.01, cap_style="flat"))
        parts = [trimesh.creation.extrude_polygon(piece, self.wall_height)
                 for piece in getattr(walls, "geoms", [walls])]
        parts += [obstacle.mesh() for obstacle in self.obstacles]
        parts += list(self.extra_meshes)
        self.mesh = trimesh.util.concatenate(parts)
        self._solid_meshes = [m for m in self.extra_meshes if m.is_watertight]

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_spec(cls, spec: EnvironmentSpec, base_dir: Path | str = ".") -> Environment:
        """Build and validate an environment; relative file paths resolve from ``base_dir``."""
        if spec.dxf is not None:
            from camplan.environment.dxf import read_dxf

            path = Path(spec.dxf) if Path(spec.dxf).is_absolute() else Path(base_dir) / spec.dxf
            plan = read_dxf(path, spec.layers, spec.units)
            spec = spec.model_copy(update={"boundary": plan.boundary, "dxf": None,
                                           "wall_height": plan.wall_height,
                                           "obstacles": [*plan.obstacles, *spec.obstacles]})
        boundary = _valid_polygon(spec.boundary, "environment.boundary")
        tolerant_boundary = boundary.buffer(1e-9)
        obstacles = []
        for index, item in enumerate(spec.obstacles):
            where = f"environment.obstacles[{index}]"
            footprint = _valid_polygon(item.polygon, f"{where}.polygon")
            if not tolerant_boundary.covers(footprint):
                raise StudyError("obstacle lies (partly) outside the boundary", field=where)
            obstacles.append(
                Obstacle(footprint, item.base, item.height, item.name or f"obstacle {index}")
            )
        meshes = [
            load_mesh(item, Path(base_dir), f"environment.meshes[{index}]")
            for index, item in enumerate(spec.meshes)
        ]
        openings = []
        for index, item in enumerate(spec.openings):
            segment = LineString(item.segment)
            if segment.length <= 0 or boundary.exterior.distance(segment.interpolate(0.5,
                                                                   normalized=True)) > 1e-6:
                raise StudyError("opening must be a segment on the boundary",
                                 field=f"environment.openings[{index}].segment")
            openings.append(segment)
        return cls(boundary, spec.wall_height, obstacles, meshes, openings)

    @classmethod
    def box(
        cls, width: float, depth: float, wall_height: float, obstacles: list[ObstacleSpec] = ()
    ) -> Environment:
        """A rectangular room ``[0, width] × [0, depth]`` (metres), for notebooks and tests."""
        spec = EnvironmentSpec(
            boundary=[(0, 0), (width, 0), (width, depth), (0, depth)],
            wall_height=wall_height,
            obstacles=list(obstacles),
        )
        return cls.from_spec(spec)

    # ------------------------------------------------------------------ queries
    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Floor-plan bounding box ``(xmin, ymin, xmax, ymax)`` in metres."""
        return tuple(self.boundary.bounds)

    @property
    def floor_area(self) -> float:
        """Area (m²) inside the boundary and outside every floor-standing obstacle."""
        standing = [o.footprint for o in self.obstacles if o.base <= FLOOR_CLEARANCE]
        return float(self.boundary.difference(shapely.union_all(standing)).area) if standing \
            else float(self.boundary.area)

    def inside_boundary(self, xy: np.ndarray) -> np.ndarray:
        """(n,) bool: points (n, 2) strictly inside the boundary polygon."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return shapely.contains_xy(self.boundary, xy[:, 0], xy[:, 1])

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Free-space test. (n,) bool: points (n, 3) inside the boundary, between the floor and
        the wall height, outside every obstacle prism and every watertight extra mesh."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        free = self.inside_boundary(points[:, :2])
        free &= (points[:, 2] >= 0.0) & (points[:, 2] <= self.wall_height)
        for obstacle in self.obstacles:
            in_prism = (points[:, 2] >= obstacle.base) & (points[:, 2] <= obstacle.top)
            in_prism &= shapely.intersects_xy(obstacle.footprint, points[:, 0], points[:, 1])
            free &= ~in_prism
        for solid in self._solid_meshes:
            candidates = np.flatnonzero(free)
            if candidates.size:
                free[candidates[solid.contains(points[candidates])]] = False
        return free

    def floor_free(self, xy: np.ndarray, height: float) -> np.ndarray:
        """(n,) bool: a person can stand at ``xy`` (n, 2) with a target at ``height`` metres —
        inside the boundary and nothing between the floor and the target height."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        free = self.inside_boundary(xy)
        for obstacle in self.obstacles:
            if obstacle.base < height:
                free &= ~shapely.intersects_xy(obstacle.footprint, xy[:, 0], xy[:, 1])
        if self.extra_meshes and free.any():
            # Vertical segments floor -> target height, against the loaded meshes only.
            extra = trimesh.util.concatenate(self.extra_meshes)
            rows = np.flatnonzero(free)
            origins = np.column_stack([xy[rows], np.full(rows.size, FLOOR_CLEARANCE)])
            directions = np.tile([0.0, 0.0, 1.0], (rows.size, 1))
            hits, ray_index, _ = extra.ray.intersects_location(
                origins, directions, multiple_hits=False
            )
            blocked = ray_index[hits[:, 2] <= height]
            free[rows[blocked]] = False
            # A segment wholly inside a solid (a tall cabinet) crosses no surface: test ends.
            for solid in self._solid_meshes:
                rows = np.flatnonzero(free)
                for z in (FLOOR_CLEARANCE, height):
                    if rows.size:
                        points = np.column_stack([xy[rows], np.full(rows.size, z)])
                        inside = solid.contains(points)
                        free[rows[inside]] = False
                        rows = rows[~inside]
        return free


def load_mesh(spec: MeshSpec, base_dir: Path, field_name: str) -> trimesh.Trimesh:
    """Load, scale and place one extra mesh; any failure becomes a one-line ``StudyError``."""
    path = Path(spec.file)
    if not path.is_absolute():
        path = base_dir / path
    if not path.is_file():
        raise StudyError(f"mesh file not found: {path}", field=f"{field_name}.file")
    try:
        # unprocessed first: processing silently drops faces with NaN corners
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as error:  # trimesh raises many types for unreadable files
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise StudyError(f"mesh failed to load ({message})", field=f"{field_name}.file") from None
    if isinstance(mesh, trimesh.Trimesh) and not np.isfinite(mesh.vertices).all():
        bad = int(np.count_nonzero(~np.isfinite(mesh.vertices).all(axis=1)))
        raise StudyError(f"{bad} {'vertex' if bad == 1 else 'vertices'} with NaN or "
                         f"infinite coordinates: {path}",
                         field=f"{field_name}.file")
    if isinstance(mesh, trimesh.Trimesh):
        mesh.process()
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise StudyError(f"mesh has no triangles: {path}", field=f"{field_name}.file")
    mesh = mesh.copy()
    if not spec.z_up:
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    mesh.apply_scale(spec.scale)
    mesh.apply_transform(
        trimesh.transformations.rotation_matrix(np.radians(spec.rotate_z_deg), [0, 0, 1])
    )
    mesh.apply_translation(spec.translate)
    return mesh
