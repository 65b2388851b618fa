"""Stage 8 — report: plots and summaries of studies, matrices and placements."""

from camplan.report.plots import (
    camera_footprints,
    mesh_footprint,
    plot_cameras,
    plot_coverage_map,
    plot_floor_plan,
    plot_placement,
    plot_solver_bars,
    plot_traces,
    position_coverage,
)

__all__ = ["camera_footprints", "mesh_footprint", "plot_cameras", "plot_coverage_map",
           "plot_floor_plan", "plot_placement", "plot_solver_bars", "plot_traces",
           "position_coverage"]
