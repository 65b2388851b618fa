"""Study-file schema of the environment section (validated with pydantic)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

Point2 = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _polygon(points: list[Point2]) -> list[Point2]:
    if len(points) < 3:
        raise ValueError("a polygon needs at least 3 points")
    return points


class ObstacleSpec(_Strict):
    """A prism: a floor-plan polygon extruded from ``base`` to ``base + height`` (metres)."""

    polygon: list[Point2]
    height: float = Field(description="vertical extent in metres, > 0")
    base: float = Field(0.0, ge=0.0, description="height of the underside in metres (0 = floor)")
    name: str | None = None

    _check_polygon = field_validator("polygon")(_polygon)

    @field_validator("height")
    @classmethod
    def _positive_height(cls, value: float) -> float:
        if value <= 0:
            raise ValueError(f"height must be positive, got {value}")
        return value


class MeshSpec(_Strict):
    """An extra triangle mesh (OBJ/STL/PLY/GLB/...) loaded with trimesh.

    ``scale`` converts the file's units to metres (0.001 for a file in millimetres);
    ``translate`` (metres) and ``rotate_z_deg`` (degrees) place it after scaling.
    ``z_up: false`` rotates a Y-up file (common for OBJ/GLB) into camplan's Z-up frame.
    """

    file: str
    scale: float = Field(1.0, gt=0.0)
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate_z_deg: float = 0.0
    z_up: bool = True
    name: str | None = None


class OpeningSpec(_Strict):
    """A doorway: a gap in the boundary wall between two points on the boundary (metres)."""

    segment: tuple[Point2, Point2]
    name: str | None = None


class EnvironmentSpec(_Strict):
    """Outer boundary (walls of ``wall_height`` metres), openings in it, obstacles and meshes."""

    boundary: list[Point2]
    wall_height: float
    openings: list[OpeningSpec] = []
    obstacles: list[ObstacleSpec] = []
    meshes: list[MeshSpec] = []

    _check_boundary = field_validator("boundary")(_polygon)

    @field_validator("wall_height")
    @classmethod
    def _positive_wall(cls, value: float) -> float:
        if value <= 0:
            raise ValueError(f"wall_height must be positive, got {value}")
        return value
