"""Camera drivers behind one protocol, and the simulated camera that crops the panorama.

A driver knows its limits (a `camplan.frames.Camera`: reachable frame centres and zooms, in
panorama pixels), its speed (pan, tilt in px/s, zoom in size-units/s), moves to a frame with
`move_to` and reports where it is with `position`. `move_to` refuses a frame outside the
limits (`LimitError`) — the cycle clips before commanding, so that never happens in service;
the refusal is the last line of defence. The ONVIF driver lives in `camplan.service.onvif`.
"""

from __future__ import annotations

import io
import threading
import time
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from camplan.frames import Camera, Frame

__all__ = ["CameraDriver", "LimitError", "SimulatedCamera", "check_limits", "panorama_view"]


class LimitError(ValueError):
    """A frame outside the camera's reachable range was commanded."""


@runtime_checkable
class CameraDriver(Protocol):
    """What the motion cycle needs from a camera."""

    limits: Camera
    speed: tuple[float, float, float]

    def move_to(self, frame: Frame) -> None:
        """Start moving to ``frame`` (refuse with `LimitError` when outside `limits`)."""

    def position(self) -> Frame:
        """Where the camera is now (centre x, y and size z, panorama pixels)."""


def check_limits(limits: Camera, frame: Frame) -> Frame:
    """``frame`` as floats if every coordinate is finite and inside ``limits``; else
    `LimitError` naming the coordinate."""
    frame = Frame(float(frame[0]), float(frame[1]), float(frame[2]))
    if not all(np.isfinite(frame)):
        raise LimitError(f"frame {tuple(frame)}: not finite")
    if not limits.contains(frame):
        raise LimitError(f"frame {tuple(frame)}: outside the camera's limits pan {limits.pan}, "
                         f"tilt {limits.tilt}, zoom {limits.zoom or limits.zoom_levels}")
    return frame


class SimulatedCamera:
    """A PTZ camera simulated on a panorama image: each axis moves towards its target at its
    own speed (px/s for pan and tilt, zoom units/s), and `view` crops the panorama at the
    current position, so the page's live view really moves.

    The limits default to the whole panorama: frame centres anywhere on the image, sizes from
    ``zoom`` (default: a frame from 1/16 to 3/8 of the panorama's width)."""

    def __init__(self, panorama: str | Path, speed: tuple[float, float, float] = (400.0,
                 300.0, 100.0), zoom: tuple[float, float] | None = None,
                 clock=time.monotonic) -> None:
        from PIL import Image

        with Image.open(panorama) as image:
            self.image = image.convert("RGB")
        self.width, self.height = self.image.size
        zoom = zoom or (self.width / 64.0, self.width * 3.0 / 32.0)
        self.limits = Camera(pan=(0.0, float(self.width)), tilt=(0.0, float(self.height)),
                             zoom=(float(zoom[0]), float(zoom[1])))
        self.speed = tuple(float(s) for s in speed)
        if not all(s > 0 for s in self.speed):
            raise ValueError("speed: every axis speed must be > 0")
        self._clock = clock
        self._lock = threading.Lock()
        start = Frame(self.width / 2.0, self.height / 2.0, float(zoom[1]))
        self._from, self._to, self._since = start, start, clock()

    def move_to(self, frame: Frame) -> None:
        frame = check_limits(self.limits, frame)
        with self._lock:
            self._from = self._position_locked()
            self._to, self._since = frame, self._clock()

    def _position_locked(self) -> Frame:
        elapsed = self._clock() - self._since
        start, goal = np.array(self._from), np.array(self._to)
        step = np.clip(goal - start, -np.array(self.speed) * elapsed,
                       np.array(self.speed) * elapsed)
        return Frame(*map(float, start + step))

    def position(self) -> Frame:
        with self._lock:
            return self._position_locked()

    def arrived(self) -> bool:
        return self.position() == self._to

    def view(self, width: int = 320) -> bytes:
        """The live view at `position()` (see `panorama_view`)."""
        return panorama_view(self.image, self.position(), width)


def panorama_view(image, frame: Frame, width: int = 320, quality: int = 80) -> bytes:
    """What a camera at ``frame`` sees of the panorama ``image`` (PIL): a 4:3 JPEG ``width``
    px wide; what lies beyond the panorama is black."""
    x, y, z = frame
    box = tuple(round(v) for v in (x - 2 * z, y - 1.5 * z, x + 2 * z, y + 1.5 * z))
    buffer = io.BytesIO()
    image.crop(box).resize((width, width * 3 // 4)).save(buffer, format="JPEG", quality=quality)
    return buffer.getvalue()
