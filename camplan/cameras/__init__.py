"""Stage 2 — cameras: camera models (pinhole), mount rules and candidate poses."""

from camplan.cameras.candidates import CandidateTable, generate_candidates
from camplan.cameras.model import (
    CameraType,
    camera_axes,
    in_image,
    pixel_density,
    project,
    projected_length,
    target_segment,
)
from camplan.cameras.spec import CameraTypeSpec, MountSpec

__all__ = [
    "CameraType", "CameraTypeSpec", "CandidateTable", "MountSpec", "camera_axes",
    "generate_candidates", "in_image", "pixel_density", "project", "projected_length",
    "target_segment",
]
