"""Stage 3 — targets: sampling of positions, orientations and occluder starts."""

from camplan.targets.sampling import TargetSamples, occluder_starts, sample_targets, samples_at
from camplan.targets.spec import (
    DORI_DENSITY,
    OcclusionSpec,
    RegionSpec,
    SamplingSpec,
    TargetSpec,
    TrafficSpec,
)
from camplan.targets.traffic import TrafficPrior, random_walk_prior

__all__ = [
    "DORI_DENSITY", "OcclusionSpec", "RegionSpec", "SamplingSpec", "TargetSamples", "TargetSpec",
    "TrafficPrior", "TrafficSpec", "occluder_starts", "random_walk_prior", "sample_targets",
    "samples_at",
]
