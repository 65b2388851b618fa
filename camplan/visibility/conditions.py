"""The four visibility conditions of §3.2.2, vectorized over aligned (candidate, target) pairs.

The cheap tests come in two stages so the matrix builder can prune early:

* position stage — depends on the camera and the target *centre* only: depth of field and
  field of view (the image P' of the centre inside the finite image);
* orientation stage — depends on the target's pose and occluder too: angle of view
  (|α| ≤ Θ/2), mutual occlusion (the line of sight projected on Γ outside [β_s, β_s + β_m)),
  and the resolution requirement ‖l'‖ > T.

Environment occlusion, the expensive one, is a segment query in :mod:`.backends`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from camplan.cameras import CandidateTable
from camplan.cameras.model import in_image, project_with_axes, projected_length_with_axes
from camplan.targets import TargetSamples


class CameraArrays(NamedTuple):
    """Per-candidate columns gathered once for the hot loop (each (N,) or (N, 3))."""

    position: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    fx: np.ndarray
    fy: np.ndarray
    width: np.ndarray
    height: np.ndarray
    d_min: np.ndarray
    d_max: np.ndarray

    @classmethod
    def of(cls, candidates: CandidateTable) -> CameraArrays:
        from camplan.cameras import camera_axes

        forward, right, up = camera_axes(candidates.yaw, candidates.pitch)
        return cls(candidates.position, forward, right, up, candidates.fx, candidates.fy,
                   candidates.width, candidates.height, candidates.d_min, candidates.d_max)


def _depth_of_field_and_fov(cameras: CameraArrays, rows: np.ndarray, centre: np.ndarray,
                            shape) -> np.ndarray:
    """Shared body of the position stage: each camera column is gathered at ``rows`` and
    passed through ``shape`` so it broadcasts against ``centre``."""
    def column(values: np.ndarray) -> np.ndarray:
        return shape(values[rows])

    position = column(cameras.position)
    offset = centre - position
    distance = np.sqrt(np.einsum("...i,...i->...", offset, offset))
    ok = (distance > 0) & (distance >= column(cameras.d_min)) & (
        distance <= column(cameras.d_max))
    x, y, depth = project_with_axes(centre, position, column(cameras.forward),
                                    column(cameras.right), column(cameras.up),
                                    column(cameras.fx), column(cameras.fy))
    return ok & in_image(x, y, depth, column(cameras.width), column(cameras.height))


def position_stage(cameras: CameraArrays, cam: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(K,) bool: depth of field and field of view for camera rows ``cam`` (K,) and target
    centres ``centre`` (K, 3) in metres."""
    return _depth_of_field_and_fov(cameras, cam, centre, lambda values: values)


def position_stage_block(cameras: CameraArrays, rows: np.ndarray,
                         centres: np.ndarray) -> np.ndarray:
    """(len(rows), P) bool: the position stage for every camera of ``rows`` against every
    centre (P, 3), by broadcasting instead of per-pair gathers (the matrix builder's hot
    path)."""
    return _depth_of_field_and_fov(cameras, rows, centres[None, :, :],
                                   lambda values: values[:, None])


def angle_of_view_ok(targets: TargetSamples, tgt: np.ndarray, to_camera: np.ndarray) -> np.ndarray:
    """(K,) bool: the camera lies within the target's angle of view, |α| ≤ Θ/2, where α is the
    3D angle between v_P and C − P. ``to_camera`` (K, 3) is C − P."""
    theta = targets.theta[tgt]
    distance = np.linalg.norm(to_camera, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_alpha = (np.cos(theta) * to_camera[:, 0] + np.sin(theta) * to_camera[:, 1]) / distance
    return cos_alpha >= np.cos(targets.angle_of_view / 2) - 1e-12


def mutual_occlusion_ok(targets: TargetSamples, tgt: np.ndarray,
                        to_camera: np.ndarray) -> np.ndarray:
    """(K,) bool: the line of sight, projected on Γ and measured from the start of the angle of
    view (θ − Θ/2), does not fall in the occluder [β_s, β_s + β_m)."""
    if not targets.mutual_occlusion:
        return np.ones(len(tgt), dtype=bool)
    sight = np.arctan2(to_camera[:, 1], to_camera[:, 0])
    relative = np.mod(sight - (targets.theta[tgt] - targets.angle_of_view / 2), 2 * np.pi)
    into_occluder = np.mod(relative - targets.beta_start[tgt], 2 * np.pi)
    return np.isnan(targets.beta_start[tgt]) | (into_occluder >= targets.occluder_width)


def orientation_stage(cameras: CameraArrays, targets: TargetSamples, cam: np.ndarray,
                      tgt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For pairs that passed the position stage: ``(ok, length_px)``, each (K,).

    ``ok`` combines angle of view, mutual occlusion and ‖l'‖ > T; ``length_px`` is ‖l'‖ where
    the first two hold (0 elsewhere). Work shrinks as each test prunes.
    """
    length = np.zeros(len(cam))
    centre = targets.position[tgt]
    to_camera = cameras.position[cam] - centre
    rows = np.flatnonzero(angle_of_view_ok(targets, tgt, to_camera))
    rows = rows[mutual_occlusion_ok(targets, tgt[rows], to_camera[rows])]
    c = cam[rows]
    length[rows] = projected_length_with_axes(
        centre[rows], targets.theta[tgt[rows]], targets.half_width, cameras.position[c],
        cameras.forward[c], cameras.right[c], cameras.up[c], cameras.fx[c], cameras.fy[c])
    return length > targets.min_pixels, length


class PairReport(NamedTuple):
    """Each condition for aligned pairs, (K,) arrays — for explaining a visibility answer."""

    depth_of_field_and_fov: np.ndarray
    angle_of_view: np.ndarray
    mutual_occlusion: np.ndarray
    length_px: np.ndarray
    resolution: np.ndarray


def explain_pairs(candidates: CandidateTable, targets: TargetSamples, cam: np.ndarray,
                  tgt: np.ndarray) -> PairReport:
    """Every cheap condition for pairs (``cam`` (K,), ``tgt`` (K,)), without pruning."""
    cam = np.asarray(cam, dtype=np.int64).ravel()
    tgt = np.asarray(tgt, dtype=np.int64).ravel()
    cameras = CameraArrays.of(candidates)
    to_camera = cameras.position[cam] - targets.position[tgt]
    c = cam
    length = projected_length_with_axes(
        targets.position[tgt], targets.theta[tgt], targets.half_width, cameras.position[c],
        cameras.forward[c], cameras.right[c], cameras.up[c], cameras.fx[c], cameras.fy[c])
    return PairReport(position_stage(cameras, cam, targets.position[tgt]),
                      angle_of_view_ok(targets, tgt, to_camera),
                      mutual_occlusion_ok(targets, tgt, to_camera), length,
                      length > targets.min_pixels)
