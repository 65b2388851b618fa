"""Study-file schema of camera types and mount rules (validated with pydantic)."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from camplan.schema import StrictSpec


class _Strict(StrictSpec, BaseModel):  # BaseModel named so linters see a pydantic model
    """A section of the study file (see `camplan.schema.StrictSpec`)."""


class CameraTypeSpec(_Strict):
    """One camera model. Give the field of view (degrees) or a focal length plus pixel pitch.

    ``depth_of_field`` is the lens' usable range ``[d_min, d_max]`` in metres (default: any).
    """

    name: str
    resolution: tuple[int, int] = Field(description="image width and height in pixels")
    hfov_deg: float | None = Field(None, gt=0, lt=180)
    vfov_deg: float | None = Field(None, gt=0, lt=180)
    focal_length_mm: float | None = Field(None, gt=0)
    pixel_pitch_um: float | None = Field(None, gt=0)
    depth_of_field: tuple[float, Annotated[float, Field(allow_inf_nan=True)]] = (0.0, math.inf)
    cost: float = Field(1.0, ge=0)
    catalogue: str | None = Field(None, description="a bundled type (camplan.cameras.catalogue)")

    @model_validator(mode="before")
    @classmethod
    def _from_catalogue(cls, data):
        if isinstance(data, dict) and data.get("catalogue") is not None:
            from camplan.cameras.catalogue import expand

            return expand(data)
        return data

    @model_validator(mode="after")
    def _one_intrinsics(self) -> CameraTypeSpec:
        if min(self.resolution) <= 0:
            raise ValueError("resolution must be two positive pixel counts")
        by_fov = self.hfov_deg is not None
        by_lens = self.focal_length_mm is not None or self.pixel_pitch_um is not None
        if by_fov == by_lens:
            raise ValueError("give either hfov_deg (and optionally vfov_deg) or "
                             "focal_length_mm with pixel_pitch_um")
        if by_lens and (self.focal_length_mm is None or self.pixel_pitch_um is None):
            raise ValueError("focal_length_mm needs pixel_pitch_um (and vice versa)")
        if self.vfov_deg is not None and not by_fov:
            raise ValueError("vfov_deg needs hfov_deg")
        d_min, d_max = self.depth_of_field
        if not 0 <= d_min < d_max:
            raise ValueError(f"depth_of_field needs 0 <= d_min < d_max, got [{d_min}, {d_max}]")
        return self


class MountSpec(_Strict):
    """A rule that generates candidate camera poses.

    kind ``wall``: along the boundary walls (or obstacle faces, ``on``) every ``spacing`` metres
    at ``height``, ``offset`` metres off the surface; ``ceiling``: a grid of ``spacing`` at
    ``height`` (default just under the wall height), ``margin`` metres from the walls;
    ``points``: explicit ``[x, y, z]`` positions.

    Orientation: ``yaw`` is a count (spread evenly over ``yaw_span_deg``) or a list of degrees.
    ``yaw_reference: inward`` (the default for walls) measures yaw from the surface's normal
    into the room, so a count of 5 over a 180° span points every camera into the room.
    ``pitch_deg`` lists the tilts in degrees, negative looking down.
    ``camera_types`` names the types offered at every pose (default: all).
    """

    kind: Literal["wall", "ceiling", "points"]
    height: float | None = Field(None, ge=0)
    spacing: float | None = Field(None, gt=0)
    offset: float = Field(0.05, ge=0)
    margin: float | None = Field(None, ge=0)
    on: Literal["boundary", "obstacles", "all"] = "boundary"
    points: list[tuple[float, float, float]] = []
    yaw: int | list[float] = 8
    yaw_span_deg: float = Field(360.0, gt=0, le=360)
    yaw_reference: Literal["absolute", "inward"] | None = None
    pitch_deg: list[float] = [0.0]
    camera_types: list[str] | None = None
    name: str | None = None

    @model_validator(mode="after")
    def _complete(self) -> MountSpec:
        if self.kind == "wall" and (self.height is None or self.spacing is None):
            raise ValueError("a wall mount needs height and spacing")
        if self.kind == "ceiling" and self.spacing is None:
            raise ValueError("a ceiling mount needs spacing")
        if self.kind == "points" and not self.points:
            raise ValueError("a points mount needs a non-empty points list")
        if self.kind != "wall" and self.yaw_reference == "inward":
            raise ValueError("yaw_reference 'inward' applies to wall mounts only")
        if isinstance(self.yaw, int) and self.yaw < 1:
            raise ValueError("yaw: a count must be at least 1")
        if isinstance(self.yaw, list) and not self.yaw:
            raise ValueError("yaw: the list is empty")
        if not self.pitch_deg or any(abs(p) > 90 for p in self.pitch_deg):
            raise ValueError("pitch_deg: needs one or more angles within [-90, 90]")
        return self

    @property
    def reference(self) -> str:
        return self.yaw_reference or ("inward" if self.kind == "wall" else "absolute")
