"""Study-file schema of the environment section (validated with pydantic)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field, field_validator, model_validator

from camplan.schema import StrictSpec

Point2 = tuple[float, float]


class _Strict(StrictSpec, BaseModel):  # BaseModel named so linters see a pydantic model
    """A section of the study file (see `camplan.schema.StrictSpec`)."""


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


class DxfLayerSpec(_Strict):
    """How one DXF layer becomes geometry (see :mod:`camplan.environment.dxf`).

    ``role``: ``walls`` (the largest closed outline is the boundary, the rest interior walls)
    or ``obstacles``; by default a layer named "walls" or "boundary" has role walls.
    ``height``/``base`` in metres; ``thickness`` (metres) of walls drawn as lines.
    """

    height: float = Field(gt=0)
    base: float = Field(0.0, ge=0)
    role: Literal["walls", "obstacles"] | None = None
    thickness: float = Field(0.1, gt=0)

    def kind(self, layer_name: str) -> str:
        if self.role is not None:
            return self.role
        return "walls" if layer_name.lower() in ("walls", "boundary") else "obstacles"


class EnvironmentSpec(_Strict):
    """Outer boundary (walls of ``wall_height`` metres), openings in it, obstacles and meshes.

    Instead of ``boundary`` and ``wall_height``, a floor plan can come from a DXF file:
    ``dxf`` (path), ``layers`` (name → :class:`DxfLayerSpec`) and ``units`` of the drawing.
    """

    boundary: list[Point2] | None = None
    wall_height: float | None = None
    dxf: str | None = None
    layers: dict[str, DxfLayerSpec] = {}
    units: Literal["m", "cm", "mm", "in", "ft"] = "m"
    openings: list[OpeningSpec] = []
    obstacles: list[ObstacleSpec] = []
    meshes: list[MeshSpec] = []

    @field_validator("boundary")
    @classmethod
    def _check_boundary(cls, points: list[Point2] | None) -> list[Point2] | None:
        return None if points is None else _polygon(points)

    @field_validator("wall_height")
    @classmethod
    def _positive_wall(cls, value: float | None) -> float | None:
        if value is not None and value <= 0:
            raise ValueError(f"wall_height must be positive, got {value}")
        return value

    @model_validator(mode="after")
    def _plan_source(self) -> EnvironmentSpec:
        if self.dxf is None:
            missing = [name for name in ("boundary", "wall_height")
                       if getattr(self, name) is None]
            if missing:  # "field: problem" lets parse_study name the field
                raise ValueError(f"{missing[0]}: Field required (or give a dxf floor plan)")
        else:
            if self.boundary is not None or self.wall_height is not None:
                raise ValueError("give either a dxf file or boundary and wall_height, not both")
            if not self.layers:
                raise ValueError("a dxf floor plan needs layers (name: {height: ...})")
        return self
