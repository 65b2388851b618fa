"""Stage 7 — evaluation: Monte-Carlo mean visibility η in the continuous space."""

from camplan.evaluation.baselines import orientation_blind_study, uniform_placement
from camplan.evaluation.min_cameras import (
    MinCamerasResult,
    Step,
    min_cameras_by_fix,
    min_cameras_by_refinement,
    refinement_grid,
)
from camplan.evaluation.monte_carlo import (
    CENSUS_HEIGHTS,
    FinitePrior,
    HeightModel,
    MonteCarloEstimate,
    VisibilityMap,
    monte_carlo,
    placement_indices,
    wilson_interval,
)

__all__ = ["CENSUS_HEIGHTS", "FinitePrior", "HeightModel", "MinCamerasResult",
           "MonteCarloEstimate", "Step", "VisibilityMap", "min_cameras_by_fix",
           "min_cameras_by_refinement", "monte_carlo", "orientation_blind_study",
           "placement_indices", "refinement_grid", "uniform_placement", "wilson_interval"]
