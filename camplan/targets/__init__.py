"""Stage 3 — targets: sampling of positions, orientations and occluder starts."""

from camplan.targets.sampling import TargetSamples, occluder_starts, sample_targets
from camplan.targets.spec import (
    DORI_DENSITY,
    OcclusionSpec,
    RegionSpec,
    SamplingSpec,
    TargetSpec,
)

__all__ = [
    "DORI_DENSITY", "OcclusionSpec", "RegionSpec", "SamplingSpec", "TargetSamples", "TargetSpec",
    "occluder_starts", "sample_targets",
]
