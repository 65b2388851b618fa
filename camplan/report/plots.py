"""Floor-plan plots reusable from notebooks and the CLI (matplotlib)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.patches import Polygon as PolygonPatch
from shapely.geometry import Polygon

from camplan.cameras import CandidateTable
from camplan.environment import Environment
from camplan.visibility import VisibilityMatrix


def _patch(polygon: Polygon, **style) -> PolygonPatch:
    return PolygonPatch(np.asarray(polygon.exterior.coords), closed=True, **style)


def mesh_footprint(environment: Environment) -> list[Polygon]:
    """2D footprints of the extra meshes: the union of their triangles seen from above."""
    shapes = []
    for mesh in environment.extra_meshes:
        triangles = mesh.vertices[mesh.faces][:, :, :2]
        areas = np.abs(np.cross(triangles[:, 1] - triangles[:, 0],
                                triangles[:, 2] - triangles[:, 0]))
        union = shapely.union_all(shapely.polygons(triangles[areas > 1e-12]))
        shapes += list(getattr(union, "geoms", [union]))
    return [shape for shape in shapes if isinstance(shape, Polygon) and not shape.is_empty]


def plot_floor_plan(environment: Environment, ax: Axes | None = None) -> Axes:
    """Boundary walls (black), openings (gaps), obstacles and meshes (grey) in metres."""
    ax = ax or plt.subplots(figsize=(7, 7))[1]
    ax.add_patch(_patch(environment.boundary, fill=False, edgecolor="black", linewidth=2))
    for opening in environment.openings:
        x, y = opening.xy
        ax.plot(x, y, color="white", linewidth=3.5, solid_capstyle="butt")
    for obstacle in environment.obstacles:
        shade = 0.25 + 0.5 * (1 - min(obstacle.top / environment.wall_height, 1))
        ax.add_patch(_patch(obstacle.footprint, facecolor=str(shade), edgecolor="black",
                            linewidth=0.5))
    for shape in mesh_footprint(environment):
        ax.add_patch(_patch(shape, facecolor="0.55", edgecolor="0.3", linewidth=0.5))
    xmin, ymin, xmax, ymax = environment.bounds
    pad = 0.04 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def plot_cameras(candidates: CandidateTable, ax: Axes, chosen: np.ndarray | None = None,
                 length: float = 0.6) -> Axes:
    """Candidate locations as dots; ``chosen`` cameras as arrows along their yaw."""
    ax.plot(candidates.position[:, 0], candidates.position[:, 1], ".", color="tab:blue",
            markersize=3, alpha=0.5, label="candidate locations")
    if chosen is not None and len(chosen):
        chosen = np.asarray(chosen)
        position, yaw = candidates.position[chosen], candidates.yaw[chosen]
        ax.quiver(position[:, 0], position[:, 1], np.cos(yaw) * length, np.sin(yaw) * length,
                  angles="xy", scale_units="xy", scale=1, color="tab:red", width=0.006,
                  label="cameras")
    return ax


def position_coverage(vm: VisibilityMatrix, chosen: np.ndarray | None = None,
                      k: int = 1) -> np.ndarray:
    """(P,) per target position: with ``chosen``, the fraction of its samples seen ≥ k times;
    without, the mean number of candidates that see its samples."""
    seen = vm.times_seen(chosen)
    value = (seen >= k).astype(float) if chosen is not None else seen.astype(float)
    index = vm.targets.position_index
    return np.bincount(index, weights=value) / np.bincount(index)


def plot_coverage_map(vm: VisibilityMatrix, environment: Environment,
                      chosen: np.ndarray | None = None, k: int = 1, ax: Axes | None = None,
                      title: str | None = None) -> Axes:
    """Coverage per target position over the floor plan; positions nobody sees are crosses."""
    ax = plot_floor_plan(environment, ax)
    value = position_coverage(vm, chosen, k)
    xy = vm.targets.positions[:, :2]
    label = f"fraction of samples seen ≥ {k}×" if chosen is not None else \
        "candidates seeing a sample (mean)"
    scatter = ax.scatter(xy[:, 0], xy[:, 1], c=value, cmap="viridis", s=28, marker="s",
                         vmin=0, vmax=1 if chosen is not None else max(value.max(), 1),
                         zorder=3)
    blind = value == 0
    ax.scatter(xy[blind, 0], xy[blind, 1], marker="x", color="tab:red", s=30, zorder=4,
               label="not seen")
    ax.figure.colorbar(scatter, ax=ax, shrink=0.8, label=label)
    plot_cameras(vm.candidates, ax, chosen)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8,
              frameon=False)
    if title:
        ax.set_title(title)
    return ax
