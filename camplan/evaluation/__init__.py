"""Stage 7 — evaluation: Monte-Carlo mean visibility η in the continuous space."""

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

__all__ = ["CENSUS_HEIGHTS", "FinitePrior", "HeightModel", "MonteCarloEstimate", "VisibilityMap",
           "monte_carlo", "placement_indices", "wilson_interval"]
