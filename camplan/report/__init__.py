"""Stage 8 — report: plots and summaries of studies, matrices and placements, installation
reports and exports.

Names are imported on first use, so loading the study schema (which includes the report
options of :mod:`camplan.report.spec`) does not pull in matplotlib.
"""

from __future__ import annotations

from camplan._lazy import lazy_exports

_EXPORTS = {name: "camplan.report.plots" for name in (
    "camera_footprints", "mesh_footprint", "plot_cameras", "plot_coverage_map",
    "plot_floor_plan", "plot_placement", "plot_solver_bars", "plot_traces",
    "position_coverage")}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
