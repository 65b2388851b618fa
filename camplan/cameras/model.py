"""Pinhole camera model (dissertation §3.2.1, eq. 3.3/3.5), vectorized with broadcasting.

Conventions: yaw ψ is measured in the floor plane from +x towards +y, pitch φ from the
horizontal, positive up; both in radians. The optical axis is
v_C = (cos φ cos ψ, cos φ sin ψ, sin φ); image x grows to the camera's right, image y upwards,
both in pixels from the principal point (the image centre).

Every function broadcasts over leading dimensions, so the same code serves aligned pair lists
(shape (K,)) and camera × point grids (cameras (N, 1), points (1, M)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camplan.cameras.spec import CameraTypeSpec


@dataclass(frozen=True)
class CameraType:
    """Intrinsics of one camera model.

    Attributes:
        width, height: image size in pixels.
        fx, fy: focal length in pixels along image x and y.
        d_min, d_max: usable depth of field in metres.
        cost: price or weight of one camera of this type (MIN_CAM minimizes the sum).
    """

    name: str
    width: int
    height: int
    fx: float
    fy: float
    d_min: float = 0.0
    d_max: float = np.inf
    cost: float = 1.0

    @classmethod
    def from_spec(cls, spec: CameraTypeSpec) -> CameraType:
        width, height = spec.resolution
        if spec.hfov_deg is not None:
            fx = (width / 2) / np.tan(np.radians(spec.hfov_deg) / 2)
            fy = fx if spec.vfov_deg is None else (height / 2) / np.tan(
                np.radians(spec.vfov_deg) / 2)
        else:
            fx = fy = (spec.focal_length_mm * 1e-3) / (spec.pixel_pitch_um * 1e-6)
        d_min, d_max = spec.depth_of_field
        return cls(spec.name, width, height, float(fx), float(fy), d_min, d_max, spec.cost)

    @property
    def hfov(self) -> float:
        """Horizontal field of view, radians."""
        return 2 * np.arctan(self.width / 2 / self.fx)

    @property
    def vfov(self) -> float:
        """Vertical field of view, radians."""
        return 2 * np.arctan(self.height / 2 / self.fy)


def camera_axes(yaw: np.ndarray, pitch: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit (forward, right, up) vectors, each of shape yaw.shape + (3,), for yaw/pitch (rad)."""
    yaw = np.asarray(yaw, dtype=float)
    pitch = np.asarray(pitch, dtype=float)
    cos_yaw, sin_yaw = np.cos(yaw), np.sin(yaw)
    cos_pitch, sin_pitch = np.cos(pitch), np.sin(pitch)
    forward = np.stack([cos_pitch * cos_yaw, cos_pitch * sin_yaw, sin_pitch], axis=-1)
    right = np.stack([sin_yaw, -cos_yaw, np.zeros_like(yaw)], axis=-1)
    up = np.stack([-sin_pitch * cos_yaw, -sin_pitch * sin_yaw, cos_pitch], axis=-1)
    return forward, right, up


def project(
    points: np.ndarray,
    position: np.ndarray,
    yaw: np.ndarray,
    pitch: np.ndarray,
    fx: np.ndarray,
    fy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project 3D points (…, 3) in metres through cameras at ``position`` (…, 3).

    Returns ``(x, y, depth)``: image coordinates in pixels from the image centre and the depth
    ⟨v_C, X − C⟩ in metres along the optical axis (≤ 0 means behind the camera, where x and y
    are meaningless). This is eq. 3.5 expressed in the camera's own image axes: the point where
    the ray C→X meets the image plane at focal distance f, divided by the pixel pitch.
    """
    return project_with_axes(points, position, *camera_axes(yaw, pitch), fx, fy)


def project_with_axes(points, position, forward, right, up, fx, fy):
    """:func:`project` with precomputed camera axes (…, 3) — the hot path of the matrix."""
    offset = np.asarray(points, dtype=float) - np.asarray(position, dtype=float)
    depth = np.einsum("...i,...i->...", offset, forward)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = fx * np.einsum("...i,...i->...", offset, right) / depth
        y = fy * np.einsum("...i,...i->...", offset, up) / depth
    return x, y, depth


def in_image(x: np.ndarray, y: np.ndarray, depth: np.ndarray, width, height) -> np.ndarray:
    """Field-of-view test: in front of the camera and inside the finite image rectangle."""
    half_width, half_height = np.asarray(width) / 2, np.asarray(height) / 2
    return (depth > 0) & (np.abs(x) <= half_width) & (np.abs(y) <= half_height)


def target_segment(
    centre: np.ndarray, theta: np.ndarray, half_width: float
) -> tuple[np.ndarray, np.ndarray]:
    """End points P ± w (v_P × v_V) of the target's horizontal segment l (metres).

    ``centre`` (…, 3), pose angle ``theta`` (…) in radians, ``half_width`` w in metres.
    """
    theta = np.asarray(theta, dtype=float)
    across = np.stack([np.sin(theta), -np.cos(theta), np.zeros_like(theta)], axis=-1)
    centre = np.asarray(centre, dtype=float)
    return centre + half_width * across, centre - half_width * across


def projected_length(
    centre: np.ndarray,
    theta: np.ndarray,
    half_width: float,
    position: np.ndarray,
    yaw: np.ndarray,
    pitch: np.ndarray,
    fx: np.ndarray,
    fy: np.ndarray,
) -> np.ndarray:
    """Projected length ‖l'‖ in pixels of the target segment (eq. 3.3); 0 when an end point
    lies behind the camera."""
    return projected_length_with_axes(centre, theta, half_width, position,
                                      *camera_axes(yaw, pitch), fx, fy)


def projected_length_with_axes(centre, theta, half_width, position, forward, right, up, fx, fy):
    """:func:`projected_length` with precomputed camera axes (…, 3)."""
    end1, end2 = target_segment(centre, theta, half_width)
    x1, y1, d1 = project_with_axes(end1, position, forward, right, up, fx, fy)
    x2, y2, d2 = project_with_axes(end2, position, forward, right, up, fx, fy)
    length = np.hypot(x1 - x2, y1 - y2)
    return np.where((d1 > 0) & (d2 > 0), length, 0.0)


def pixel_density(length_px: np.ndarray, half_width: float) -> np.ndarray:
    """Pixel density ρ = ‖l'‖ / (2w) in px/m (the IEC 62676-4 DORI measure)."""
    return np.asarray(length_px) / (2 * half_width)
