"""An ONVIF PTZ camera as a `CameraDriver`, through the onvif-zeep client (SOAP over HTTP).

The driver maps panorama frames to ONVIF's normalised generic spaces: pan x ∈ [−1, 1] over
the limits' pan range, tilt y ∈ [−1, 1] over the tilt range (panorama y grows downward, ONVIF
tilt upward, so the sign flips), zoom ∈ [0, 1] with 0 the widest frame (largest z) and 1 the
narrowest. `move_to` sends ``AbsoluteMove`` (at the configured speed, normalised 0–1) and
`position` asks ``GetStatus``. Frames outside the limits are refused before anything is sent.
"""

from __future__ import annotations

from camplan.frames import Camera, Frame
from camplan.service.drivers import check_limits

__all__ = ["OnvifCamera"]


def _scale(value: float, low: float, high: float, a: float, b: float) -> float:
    """``value`` in [low, high] mapped linearly onto [a, b] (the midpoint for a zero range)."""
    if high == low:
        return 0.5 * (a + b)
    return a + (value - low) / (high - low) * (b - a)


class OnvifCamera:
    """A PTZ camera at ``host:port`` speaking ONVIF (device, media and PTZ services).

    limits: reachable frames in panorama pixels (the panorama must be the camera's own
    pan/tilt range); speed: pan, tilt (px/s), zoom (units/s) — sent normalised by the range
    covered in one second; timeout: seconds per SOAP call."""

    def __init__(self, host: str, port: int, user: str, password: str, limits: Camera,
                 speed: tuple[float, float, float] = (400.0, 300.0, 100.0),
                 timeout: float = 5.0) -> None:
        from onvif import ONVIFCamera
        from zeep.transports import Transport

        self.limits = limits
        self.speed = tuple(float(s) for s in speed)
        transport = Transport(timeout=timeout, operation_timeout=timeout)
        self._camera = ONVIFCamera(host, port, user, password, no_cache=True,
                                   transport=transport)
        media = self._camera.create_media_service()
        self._profile = media.GetProfiles()[0].token
        self._ptz = self._camera.create_ptz_service()

    # panorama frame ↔ ONVIF normalised position
    def to_onvif(self, frame: Frame) -> tuple[float, float, float]:
        lim = self.limits
        z_low, z_high = lim.zoom_bounds
        return (_scale(frame.x, *lim.pan, -1.0, 1.0), _scale(frame.y, *lim.tilt, 1.0, -1.0),
                _scale(frame.z, z_low, z_high, 1.0, 0.0))

    def from_onvif(self, pan: float, tilt: float, zoom: float) -> Frame:
        lim = self.limits
        z_low, z_high = lim.zoom_bounds
        return Frame(_scale(pan, -1.0, 1.0, *lim.pan), _scale(tilt, 1.0, -1.0, *lim.tilt),
                     _scale(zoom, 1.0, 0.0, z_low, z_high))

    def move_to(self, frame: Frame) -> None:
        frame = check_limits(self.limits, frame)
        pan, tilt, zoom = self.to_onvif(frame)
        lim = self.limits
        z_low, z_high = lim.zoom_bounds
        spans = (lim.pan[1] - lim.pan[0], lim.tilt[1] - lim.tilt[0], z_high - z_low)
        speed = [min(1.0, s / span) if span > 0 else 1.0 for s, span in
                 zip(self.speed, spans, strict=True)]
        self._ptz.AbsoluteMove({
            "ProfileToken": self._profile,
            "Position": {"PanTilt": {"x": pan, "y": tilt}, "Zoom": {"x": zoom}},
            "Speed": {"PanTilt": {"x": speed[0], "y": speed[1]}, "Zoom": {"x": speed[2]}},
        })

    def position(self) -> Frame:
        status = self._ptz.GetStatus({"ProfileToken": self._profile})
        where = status.Position
        return self.from_onvif(float(where.PanTilt.x), float(where.PanTilt.y),
                               float(where.Zoom.x))
