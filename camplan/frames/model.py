"""The frame-selection model: a PTZ camera's reachable frames, requests and a solution.

Everything lives in panorama coordinates (any length unit, e.g. degrees of pan and tilt; x grows
to the right, y upwards). A camera frame c = (x, y, z) is a rectangle centred at (x, y) whose
size parameter z ("zoom", "resolution" in seed 000 ch. 4) fixes its width ``aspect[0]·z`` and
height ``aspect[1]·z`` (4z × 3z by default, as in the seeds). A request is any axis-aligned
rectangle with a desired size z_i and a utility u_i (000 §4.3.1; a Co-Opticon request, 000
§2.6.1 / 001 §3.1, is the frame-shaped special case).

Request file format (YAML or JSON), read by `Requests.load`::

    camera:
      pan: [-30, 30]          # reachable frame-centre x range
      tilt: [-10, 10]         # reachable frame-centre y range
      zoom: [1, 5]            # continuous zoom range  (or)  zoom_levels: [1, 2, 3]
      aspect: [4, 3]          # optional, default [4, 3]
    panorama: pano.png        # optional; only used for drawing
    requests:
      - {x: 0, y: 1, z: 2}                      # a frame-shaped request: centre and size
      - {x0: -5, y0: -2, x1: 3, y1: 4, z: 1.5, u: 2}   # a rectangle, desired size, utility
      - {x0: 1, y0: 1, x1: 2, y1: 3}            # z defaults to max(w/4, h/3) (the frame
                                                # size that just contains the rectangle)

Each request may carry an ``id`` (a user name, kept for the caller) and ``u`` (utility ≥ 0,
default 1). Every request must overlap the camera's field of view (the union of its reachable
frames); anything else is a one-line `camplan.errors.StudyError` naming the field.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from camplan.errors import StudyError

__all__ = ["TOLERANCE", "Camera", "Frame", "Requests", "Solution"]

#: Relative slack (times the camera's extent) within which a frame counts as reachable; it
#: absorbs the rounding of frame centres computed from request edges. The only one.
TOLERANCE = 1e-9


def _pair(value, name: str, *, positive: bool = False, ordered: bool = True
          ) -> tuple[float, float]:
    """A validated pair of finite floats (``[low, high]`` with low ≤ high when ordered)."""
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        raise StudyError("must be a pair [low, high] of numbers", field=name) from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise StudyError(f"must be finite, got [{low}, {high}]", field=name)
    if ordered and low > high:
        raise StudyError(f"needs low <= high, got [{low}, {high}]", field=name)
    if positive and min(low, high) <= 0:
        raise StudyError(f"must be > 0, got [{low}, {high}]", field=name)
    return low, high


class Frame(NamedTuple):
    """A camera frame: centre (x, y) and size z; width aspect[0]·z, height aspect[1]·z."""

    x: float
    y: float
    z: float

    def rect(self, aspect: tuple[float, float] = (4.0, 3.0)) -> tuple[float, float, float, float]:
        """The frame as ``(x0, y0, x1, y1)`` in panorama units."""
        half_w, half_h = 0.5 * aspect[0] * self.z, 0.5 * aspect[1] * self.z
        return (self.x - half_w, self.y - half_h, self.x + half_w, self.y + half_h)


@dataclass(frozen=True)
class Camera:
    """Reachable frames of one PTZ camera, in panorama coordinates (any unit, e.g. degrees).

    ``pan`` and ``tilt`` bound the frame CENTRE; exactly one of ``zoom`` (a continuous range
    [z_min, z_max]) and ``zoom_levels`` (m discrete sizes) is given; a frame of size z is
    ``aspect[0]·z`` wide and ``aspect[1]·z`` high.
    """

    pan: tuple[float, float]
    tilt: tuple[float, float]
    zoom: tuple[float, float] | None = None
    zoom_levels: tuple[float, ...] | None = None
    aspect: tuple[float, float] = (4.0, 3.0)

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # frozen: normalise once, here
        set_(self, "pan", _pair(self.pan, "camera.pan"))
        set_(self, "tilt", _pair(self.tilt, "camera.tilt"))
        set_(self, "aspect", _pair(self.aspect, "camera.aspect", positive=True, ordered=False))
        if (self.zoom is None) == (self.zoom_levels is None):
            raise StudyError("give exactly one of zoom: [z_min, z_max] and zoom_levels: [...]",
                             field="camera.zoom")
        if self.zoom is not None:
            set_(self, "zoom", _pair(self.zoom, "camera.zoom", positive=True))
        else:
            try:
                levels = np.asarray(self.zoom_levels, dtype=float).ravel()
            except (TypeError, ValueError):
                raise StudyError("must be a list of numbers", field="camera.zoom_levels") from None
            if levels.size == 0:
                raise StudyError("must hold at least one level", field="camera.zoom_levels")
            bad = np.flatnonzero(~np.isfinite(levels) | (levels <= 0))
            if bad.size:
                raise StudyError(f"must be finite and > 0, got {levels[bad[0]]}",
                                 field=f"camera.zoom_levels[{bad[0]}]")
            set_(self, "zoom_levels", tuple(float(v) for v in np.unique(levels)))

    @property
    def discrete(self) -> bool:
        """True when the zoom is a discrete set of levels."""
        return self.zoom_levels is not None

    @property
    def zoom_bounds(self) -> tuple[float, float]:
        """Smallest and largest reachable size z."""
        if self.zoom is not None:
            return self.zoom
        return (self.zoom_levels[0], self.zoom_levels[-1])

    @property
    def _slack(self) -> float:
        z_max = self.zoom_bounds[1]
        extent = max(self.pan[1] - self.pan[0], self.tilt[1] - self.tilt[0], z_max, 1.0)
        return TOLERANCE * extent

    def view(self) -> tuple[float, float, float, float]:
        """The field of view ``(x0, y0, x1, y1)``: the union of all reachable frames."""
        z_max = self.zoom_bounds[1]
        half_w, half_h = 0.5 * self.aspect[0] * z_max, 0.5 * self.aspect[1] * z_max
        return (self.pan[0] - half_w, self.tilt[0] - half_h,
                self.pan[1] + half_w, self.tilt[1] + half_h)

    def clip(self, frame: Sequence[float]) -> Frame:
        """The nearest reachable frame: centre clipped to the box, size to the range/levels."""
        x, y, z = (float(v) for v in frame)
        x = min(max(x, self.pan[0]), self.pan[1])
        y = min(max(y, self.tilt[0]), self.tilt[1])
        if self.zoom is not None:
            z = min(max(z, self.zoom[0]), self.zoom[1])
        else:
            levels = np.asarray(self.zoom_levels)
            z = float(levels[np.argmin(np.abs(levels - z))])
        return Frame(x, y, z)

    def contains(self, frame: Sequence[float]) -> bool:
        """Whether ``frame`` is reachable (within `TOLERANCE` of the camera's extent)."""
        x, y, z = (float(v) for v in frame)
        slack = self._slack
        if not (self.pan[0] - slack <= x <= self.pan[1] + slack
                and self.tilt[0] - slack <= y <= self.tilt[1] + slack):
            return False
        if self.zoom is not None:
            return self.zoom[0] - slack <= z <= self.zoom[1] + slack
        return bool(np.min(np.abs(np.asarray(self.zoom_levels) - z)) <= slack)

    @classmethod
    def from_dict(cls, data: dict) -> Camera:
        """A camera from the ``camera:`` mapping of a request file (see the module docstring)."""
        if not isinstance(data, dict):
            raise StudyError("must be a mapping with pan, tilt and zoom or zoom_levels",
                             field="camera")
        known = {"pan", "tilt", "zoom", "zoom_levels", "aspect"}
        for key in data:
            if key not in known:
                raise StudyError(f"unknown field (expected one of {sorted(known)})",
                                 field=f"camera.{key}")
        for key in ("pan", "tilt"):
            if key not in data:
                raise StudyError("is required", field=f"camera.{key}")
        return cls(pan=data["pan"], tilt=data["tilt"], zoom=data.get("zoom"),
                   zoom_levels=data.get("zoom_levels"), aspect=data.get("aspect", (4.0, 3.0)))


def _column(values, n: int | None, name: str) -> np.ndarray:
    """A 1-D float array (copied, read-only)."""
    try:
        array = np.array(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise StudyError("must be an array of numbers", field=f"requests.{name}") from None
    if n is not None and array.size != n:
        raise StudyError(f"has {array.size} values, expected {n}", field=f"requests.{name}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Requests:
    """n requested rectangles as arrays of shape (n,) each, in panorama units.

    ``x0 < x1``, ``y0 < y1`` bound the rectangle; ``z > 0`` is the desired size (for a
    frame-shaped request its own size parameter; for the satellite variant any value > 0);
    ``u ≥ 0`` is the utility (default 1), used by the CRR metric. At least one request.
    """

    x0: np.ndarray
    y0: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    z: np.ndarray
    u: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        n = np.asarray(self.x0).size
        if n == 0:
            raise StudyError("must hold at least one request", field="requests")
        set_ = object.__setattr__
        for name in ("x0", "y0", "x1", "y1", "z"):
            set_(self, name, _column(getattr(self, name), n, name))
        set_(self, "u", _column(np.ones(n) if self.u is None else self.u, n, "u"))
        for name in ("x0", "y0", "x1", "y1", "z", "u"):
            bad = np.flatnonzero(~np.isfinite(getattr(self, name)))
            if bad.size:
                raise StudyError("must be finite", field=f"requests[{bad[0]}].{name}")
        for low, high in (("x0", "x1"), ("y0", "y1")):
            bad = np.flatnonzero(getattr(self, high) <= getattr(self, low))
            if bad.size:
                raise StudyError(f"must be > {low}", field=f"requests[{bad[0]}].{high}")
        for name, test, text in (("z", self.z <= 0, "must be > 0"),
                                 ("u", self.u < 0, "must be >= 0")):
            bad = np.flatnonzero(test)
            if bad.size:
                raise StudyError(f"{text}, got {getattr(self, name)[bad[0]]}",
                                 field=f"requests[{bad[0]}].{name}")

    def __len__(self) -> int:
        return int(self.x0.size)

    @property
    def area(self) -> np.ndarray:
        """Area of every request, shape (n,)."""
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    @classmethod
    def from_frames(cls, frames, aspect: tuple[float, float] = (4.0, 3.0),
                    u=None) -> Requests:
        """Frame-shaped requests from an (n, 3) array of centres and sizes ``(x, y, z)``."""
        array = np.asarray(frames, dtype=float)
        if array.ndim != 2 or array.shape[1] != 3:
            raise StudyError(f"must be an (n, 3) array of (x, y, z), got shape {array.shape}",
                             field="requests")
        x, y, z = array.T
        bad = np.flatnonzero(~(z > 0))
        if bad.size:
            raise StudyError(f"must be > 0, got {z[bad[0]]}", field=f"requests[{bad[0]}].z")
        half_w, half_h = 0.5 * aspect[0] * z, 0.5 * aspect[1] * z
        return cls(x - half_w, y - half_h, x + half_w, y + half_h, z, u)

    @classmethod
    def from_rects(cls, rects, z=None, u=None, aspect: tuple[float, float] = (4.0, 3.0)
                   ) -> Requests:
        """Requests from an (n, 4) array ``(x0, y0, x1, y1)``; ``z`` defaults to the size of
        the smallest frame containing each rectangle, ``max(w/aspect[0], h/aspect[1])``."""
        array = np.asarray(rects, dtype=float)
        if array.ndim != 2 or array.shape[1] != 4:
            raise StudyError(f"must be an (n, 4) array of (x0, y0, x1, y1), got shape "
                             f"{array.shape}", field="requests")
        x0, y0, x1, y1 = array.T
        if z is None:
            z = np.maximum((x1 - x0) / aspect[0], (y1 - y0) / aspect[1])
        return cls(x0, y0, x1, y1, z, u)

    def check_reachable(self, camera: Camera) -> None:
        """Raise a one-line error for the first request outside the camera's field of view."""
        vx0, vy0, vx1, vy1 = camera.view()
        outside = (self.x1 <= vx0) | (self.x0 >= vx1) | (self.y1 <= vy0) | (self.y0 >= vy1)
        bad = np.flatnonzero(outside)
        if bad.size:
            i = bad[0]
            raise StudyError(
                f"lies outside the camera's field of view [{vx0:g}, {vx1:g}] x [{vy0:g}, "
                f"{vy1:g}]: [{self.x0[i]:g}, {self.x1[i]:g}] x [{self.y0[i]:g}, {self.y1[i]:g}]",
                field=f"requests[{i}]")

    @classmethod
    def load(cls, path: str | Path) -> tuple[Requests, Camera]:
        """Requests and camera from a YAML or JSON file (format in the module docstring)."""
        path = Path(path)
        try:
            return cls.from_document(_read_document(path))
        except StudyError as error:
            raise error.with_path(str(path)) from None

    @classmethod
    def from_document(cls, data) -> tuple[Requests, Camera]:
        """Requests and camera from an already parsed request document (a mapping)."""
        if not isinstance(data, dict):
            raise StudyError("the file must hold a mapping with camera and requests")
        for key in data:
            if key not in ("camera", "requests", "panorama"):
                raise StudyError("unknown field (expected camera, requests, panorama)",
                                 field=key)
        if "camera" not in data:
            raise StudyError("is required", field="camera")
        camera = Camera.from_dict(data["camera"])
        entries = data.get("requests")
        if not isinstance(entries, list) or not entries:
            raise StudyError("must be a non-empty list of requests", field="requests")
        columns = np.array([_entry(i, e, camera.aspect) for i, e in enumerate(entries)])
        requests = cls(*columns.T)
        requests.check_reachable(camera)
        return requests, camera


def _entry(i: int, entry, aspect: tuple[float, float]) -> tuple[float, ...]:
    """One request mapping → ``(x0, y0, x1, y1, z, u)`` (validated later, as arrays)."""
    where = f"requests[{i}]"
    if not isinstance(entry, dict):
        raise StudyError("must be a mapping (x, y, z) or (x0, y0, x1, y1[, z])", field=where)
    frame_keys, rect_keys = {"x", "y", "z"}, {"x0", "y0", "x1", "y1"}
    allowed = frame_keys | rect_keys | {"u", "id"}
    for key in entry:
        if key not in allowed:
            raise StudyError(f"unknown field (expected {sorted(allowed)})", field=f"{where}.{key}")

    def number(key: str) -> float:
        value = entry[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise StudyError(f"must be a number, got {value!r}", field=f"{where}.{key}")
        return float(value)

    u = number("u") if "u" in entry else 1.0
    if rect_keys & set(entry):
        missing = sorted(rect_keys - set(entry))
        if missing or {"x", "y"} & set(entry):
            raise StudyError("a rectangle needs x0, y0, x1, y1 (and no x, y)"
                             + (f"; missing {missing[0]}" if missing else ""), field=where)
        x0, y0, x1, y1 = (number(k) for k in ("x0", "y0", "x1", "y1"))
        z = number("z") if "z" in entry else max((x1 - x0) / aspect[0], (y1 - y0) / aspect[1])
        return (x0, y0, x1, y1, z, u)
    missing = sorted(frame_keys - set(entry))
    if missing:
        raise StudyError("is required for a frame-shaped request", field=f"{where}.{missing[0]}")
    x, y, z = number("x"), number("y"), number("z")
    half_w, half_h = 0.5 * aspect[0] * z, 0.5 * aspect[1] * z
    if not z > 0:
        raise StudyError(f"must be > 0, got {z}", field=f"{where}.z")
    return (x - half_w, y - half_h, x + half_w, y + half_h, z, u)


def _read_document(path: Path):
    """Parse a YAML (or JSON) file; unreadable or malformed files are one-line errors."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise StudyError(f"cannot read the file ({getattr(error, 'strerror', None) or error})"
                         ) from None
    if path.suffix.lower() == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as error:
            raise StudyError(f"not valid JSON: {error.msg} (line {error.lineno})") from None
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise StudyError(f"not valid YAML{where}: {getattr(error, 'problem', error)}") from None


class Solution(NamedTuple):
    """What every frame-selection algorithm returns.

    ``frame`` is always reachable (`Camera.contains`); ``value`` is
    `camplan.frames.metrics.total` at that frame; ``guarantee`` is 0.0 for an exact answer
    and ε when value ≥ (1 − ε)·optimum (1.0: no bound on the continuous optimum, e.g. a grid
    search); ``evaluations`` counts candidate frames evaluated (a work count for benchmarks).
    """

    frame: Frame
    value: float
    guarantee: float
    evaluations: int
