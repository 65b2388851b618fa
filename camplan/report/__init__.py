"""Stage 8 — report: plots and summaries of studies, matrices and placements."""

from camplan.report.plots import (
    mesh_footprint,
    plot_cameras,
    plot_coverage_map,
    plot_floor_plan,
    position_coverage,
)

__all__ = ["mesh_footprint", "plot_cameras", "plot_coverage_map", "plot_floor_plan",
           "position_coverage"]
