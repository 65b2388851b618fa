"""Study-file schema of the target space (validated with pydantic)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field, model_validator

from camplan.schema import StrictSpec

#: IEC 62676-4 pixel densities in px/m for the DORI levels.
DORI_DENSITY = {"detect": 25.0, "observe": 62.5, "recognize": 125.0, "identify": 250.0}


class _Strict(StrictSpec, BaseModel):  # BaseModel named so linters see a pydantic model
    """A section of the study file (see `camplan.schema.StrictSpec`)."""


class SamplingSpec(_Strict):
    """How target positions are drawn on the plane Γ.

    ``grid``: cell centres every ``spacing`` metres. ``random``: ``count`` uniform points.
    ``stratified``: ``count`` cells, one uniform point in each. ``systematic``: ``count`` cells,
    the same random offset in every cell. The random methods take ``seed``.
    ``trajectory`` (the dissertation's Fig. 3.4d, where people keep to walkways): points every
    ``spacing`` metres of arc length along each polyline of ``paths`` ([[x, y], ...] in
    metres), the first half a spacing from the path's start, as grid cells are centred.
    """

    method: Literal["grid", "random", "stratified", "systematic", "trajectory"] = "grid"
    spacing: float | None = Field(None, gt=0)
    count: int | None = Field(None, ge=1)
    seed: int = 0
    paths: list[list[tuple[float, float]]] | None = None

    @model_validator(mode="after")
    def _parameters(self) -> SamplingSpec:
        if self.method in ("grid", "trajectory") and self.spacing is None:
            raise ValueError(f"{self.method} sampling needs spacing (metres)")
        if self.method not in ("grid", "trajectory") and self.count is None:
            raise ValueError(f"{self.method} sampling needs count")
        if self.method == "trajectory":
            if not self.paths or any(len(path) < 2 for path in self.paths):
                raise ValueError("trajectory sampling needs paths, each of at least 2 points")
        elif self.paths is not None:
            raise ValueError("paths apply to trajectory sampling only")
        return self


class RegionSpec(_Strict):
    """A part of the floor sampled with its own density, e.g. a secured area.

    ``density`` multiplies the number of samples per square metre (4 = four times denser,
    i.e. half the grid spacing); ``spacing`` (grid sampling) or ``count`` (random, stratified
    and systematic sampling) set it explicitly instead.
    """

    polygon: list[tuple[float, float]]
    density: float = Field(1.0, gt=0)
    spacing: float | None = Field(None, gt=0)
    count: int | None = Field(None, ge=1)
    name: str | None = None

    @model_validator(mode="after")
    def _polygon(self) -> RegionSpec:
        if len(self.polygon) < 3:
            raise ValueError("a polygon needs at least 3 points")
        return self


class OcclusionSpec(_Strict):
    """Worst-case mutual occlusion (§3.3): any occluder of width ``beta_deg`` inside the angle
    of view is covered by one of the discretized occluders of width ``beta_m_deg`` (> beta;
    default 1.5 × beta), whose starts are ``beta_m − beta`` apart."""

    beta_deg: float = Field(gt=0, lt=360)
    beta_m_deg: float | None = Field(None, gt=0, lt=360)

    @model_validator(mode="after")
    def _wider(self) -> OcclusionSpec:
        if self.beta_m_deg is not None and self.beta_m_deg <= self.beta_deg:
            raise ValueError("beta_m_deg must be larger than beta_deg")
        return self

    @property
    def beta_m(self) -> float:
        """Discretized occluder width in degrees."""
        return 1.5 * self.beta_deg if self.beta_m_deg is None else self.beta_m_deg


class TrafficSpec(_Strict):
    """A traffic prior for the target weights: the random walk of §3.5.1 between the
    environment's openings (see :func:`camplan.targets.traffic.random_walk_prior`). Needs grid
    sampling without regions."""

    model: Literal["random_walk"] = "random_walk"
    move: float = Field(0.5, gt=0, lt=1)
    toward: float = Field(0.99, ge=0, le=1)
    destination: Literal["other", "nearest"] = "other"


class TargetSpec(_Strict):
    """Targets: square patches of edge ``size`` (2w, metres) centred on the plane at ``height``.

    The resolution requirement is ``min_pixels`` (T, the projected length ‖l'‖ must exceed it),
    or a pixel density: ``dori`` (detect / observe / recognize / identify) or ``min_density``
    in px/m; T = density × size. Without any of them every visible target counts.
    """

    height: float = Field(gt=0)
    sampling: SamplingSpec
    regions: list[RegionSpec] = []
    orientations: int = Field(8, ge=1)
    orientation_offset_deg: float = 0.0
    size: float = Field(gt=0)
    angle_of_view_deg: float = Field(180.0, gt=0, le=360)
    min_pixels: float | None = Field(None, ge=0)
    dori: Literal["detect", "observe", "recognize", "identify"] | None = None
    min_density: float | None = Field(None, gt=0)
    occlusion: OcclusionSpec | None = None
    traffic: TrafficSpec | None = None

    @model_validator(mode="after")
    def _one_threshold(self) -> TargetSpec:
        if self.traffic is not None and (self.sampling.method != "grid" or self.regions):
            raise ValueError("a traffic prior needs grid sampling without regions")
        if self.sampling.method == "trajectory" and self.regions:
            raise ValueError("regions apply to area sampling, not to trajectory sampling")
        given = [name for name in ("min_pixels", "dori", "min_density")
                 if getattr(self, name) is not None]
        if len(given) > 1:
            raise ValueError(f"give one resolution requirement, not {' and '.join(given)}")
        if self.occlusion is not None and self.occlusion.beta_m >= self.angle_of_view_deg:
            raise ValueError("occlusion beta_m_deg must be smaller than angle_of_view_deg")
        return self

    @property
    def threshold_pixels(self) -> float:
        """T in pixels."""
        if self.min_pixels is not None:
            return self.min_pixels
        if self.dori is not None:
            return DORI_DENSITY[self.dori] * self.size
        if self.min_density is not None:
            return self.min_density * self.size
        return 0.0
