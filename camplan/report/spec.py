"""Study-file schema of the optional ``report:`` section: recording and storage options for
the bitrate model, the DORI edition, and an optional georeference for GeoJSON exports."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from camplan.schema import StrictSpec


class _Strict(StrictSpec, BaseModel):  # BaseModel named so linters see a pydantic model
    """A section of the study file (see `camplan.schema.StrictSpec`)."""


class GeoreferenceSpec(_Strict):
    """Where the plan's origin lies on Earth: ``lon``, ``lat`` in degrees (WGS 84), and the
    plan's +x axis turned ``rotation_deg`` counter-clockwise from east."""

    lon: float = Field(ge=-180, le=180)
    lat: float = Field(ge=-85, le=85)
    rotation_deg: float = 0.0


class ReportSpec(_Strict):
    """Installation-report options (all optional; defaults in brackets).

    ``fps`` frames per second [15]; ``codec`` h264 | h265 | mjpeg [h264]; ``bits_per_pixel``
    overrides the codec's rule-of-thumb bits per pixel per frame (see
    :mod:`camplan.report.bitrate`); ``recording`` continuous | motion [continuous], with
    ``motion_fraction`` the share of time motion recording runs [0.3]; ``retention_days``
    [30]; ``dori_edition`` of IEC 62676-4, "2015" (DORI) or "2025" (OODPCVS) ["2015"];
    ``georeference`` for the GeoJSON export [none: local metres].
    """

    fps: float = Field(15.0, gt=0, le=120)
    codec: Literal["h264", "h265", "mjpeg"] = "h264"
    bits_per_pixel: float | None = Field(None, gt=0, le=24)
    recording: Literal["continuous", "motion"] = "continuous"
    motion_fraction: float = Field(0.3, gt=0, le=1)
    retention_days: float = Field(30.0, gt=0)
    dori_edition: Literal["2015", "2025"] = "2015"
    georeference: GeoreferenceSpec | None = None
