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
    ax.add_patch(_patch(environment.boundary, fill=False, edgecolor="black", linewidth=2,
                        zorder=4))
    for opening in environment.openings:
        x, y = opening.xy
        ax.plot(x, y, color="white", linewidth=3.5, solid_capstyle="butt", zorder=4)
    for obstacle in environment.obstacles:
        shade = 0.25 + 0.5 * (1 - min(obstacle.top / environment.wall_height, 1))
        ax.add_patch(_patch(obstacle.footprint, facecolor=str(shade), edgecolor="black",
                            linewidth=0.5, zorder=3))
    for shape in mesh_footprint(environment):
        ax.add_patch(_patch(shape, facecolor="0.55", edgecolor="0.3", linewidth=0.5, zorder=3))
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


def camera_footprints(environment: Environment, cameras: CandidateTable, targets,
                      cell: float = 0.1, backend: str = "auto") -> list:
    """What each camera sees on the target plane: the floor cells (``cell`` metres) whose
    centre a frontal target there would reach, i.e. in the field of view and depth of field,
    projecting to more than T pixels when facing the camera, with a clear line of sight.
    Returns one shapely geometry per camera (possibly empty)."""
    from camplan.visibility import make_backend
    from camplan.visibility.conditions import CameraArrays, position_stage_block

    height = float(targets.position[0, 2]) if len(targets) else 1.5
    xmin, ymin, xmax, ymax = environment.bounds
    gx, gy = np.meshgrid(np.arange(xmin + cell / 2, xmax, cell),
                         np.arange(ymin + cell / 2, ymax, cell), indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    xy = xy[environment.floor_free(xy, height)]
    centres = np.column_stack([xy, np.full(len(xy), height)])
    arrays = CameraArrays.of(cameras)
    occlusion = make_backend(backend, environment.mesh)
    shapes = []
    for row in range(len(cameras)):
        seen = position_stage_block(arrays, np.array([row]), centres)[0]
        distance = np.linalg.norm(centres - cameras.position[row], axis=1)
        if targets.min_pixels > 0:  # frontal projected length ≈ f · 2w / d
            seen &= min(cameras.fx[row], cameras.fy[row]) * 2 * targets.half_width / np.maximum(
                distance, 1e-9) > targets.min_pixels
        rows = np.flatnonzero(seen)
        if rows.size:
            blocked = occlusion.blocked(np.repeat(cameras.position[[row]], rows.size, axis=0),
                                        centres[rows])
            rows = rows[~blocked]
        half = cell / 2 * 1.01  # overlapping squares merge into one clean outline
        squares = shapely.box(xy[rows, 0] - half, xy[rows, 1] - half,
                              xy[rows, 0] + half, xy[rows, 1] + half)
        shapes.append(shapely.union_all(squares).simplify(cell / 4) if rows.size
                      else shapely.Polygon())
    return shapes


def plot_placement(environment: Environment, cameras: CandidateTable, targets=None,
                   eta_map=None, ax: Axes | None = None, title: str | None = None,
                   footprints: bool = True) -> Axes:
    """Floor plan, the η heat map (a :class:`~camplan.evaluation.VisibilityMap`), each
    camera's footprint (translucent) and the cameras as arrows."""
    ax = plot_floor_plan(environment, ax)
    if eta_map is not None:
        mesh = ax.pcolormesh(eta_map.x_edges, eta_map.y_edges, np.ma.masked_invalid(
            eta_map.eta).T, cmap="viridis", vmin=0, vmax=1, alpha=0.85, zorder=1)
        outline = _patch(environment.boundary, fill=False, edgecolor="none")
        ax.add_patch(outline)
        mesh.set_clip_path(outline)  # no heat outside the walls
        ax.figure.colorbar(mesh, ax=ax, shrink=0.8, label="η (Monte Carlo)")
    colours = plt.get_cmap("tab10")
    if footprints and targets is not None and len(cameras):
        for index, shape in enumerate(camera_footprints(environment, cameras, targets)):
            for piece in getattr(shape, "geoms", [shape]):
                if isinstance(piece, Polygon) and not piece.is_empty:
                    ax.add_patch(_patch(piece, fill=False,
                                        edgecolor=colours(index % 10), linewidth=1.2,
                                        zorder=2))
    length = 0.06 * max(environment.bounds[2] - environment.bounds[0],
                        environment.bounds[3] - environment.bounds[1])
    for index in range(len(cameras)):
        (x, y, _), yaw = cameras.position[index], cameras.yaw[index]
        ax.annotate("", xy=(x + length * np.cos(yaw), y + length * np.sin(yaw)), xytext=(x, y),
                    arrowprops={"arrowstyle": "-|>", "color": colours(index % 10), "lw": 2},
                    zorder=5)
        ax.plot(x, y, "o", color=colours(index % 10), markersize=6, zorder=5)
        ax.annotate(str(index + 1), (x, y), textcoords="offset points", xytext=(4, 4),
                    fontsize=7, zorder=6)
    if title:
        ax.set_title(title)
    return ax


def plot_traces(results: dict, ax: Axes | None = None, bounds: bool = True) -> Axes:
    """Convergence: objective (solid) and bound (dotted) against seconds, one colour per
    solver. ``results`` maps a label to a solver result (with ``trace`` rows (s, obj, bound))."""
    ax = ax or plt.subplots(figsize=(7, 4.5))[1]
    colours = plt.get_cmap("tab10")
    for index, (label, result) in enumerate(results.items()):
        trace = np.array([[np.nan if v is None else v for v in row] for row in result.trace],
                         dtype=float).reshape(-1, 3)
        if not len(trace):
            continue
        seconds = np.maximum(trace[:, 0], 1e-4)
        ax.step(seconds, trace[:, 1], where="post", color=colours(index % 10), label=label)
        if bounds and np.isfinite(trace[:, 2]).any():
            ax.step(seconds, trace[:, 2], where="post", color=colours(index % 10),
                    linestyle=":", label=f"{label} bound")
    ax.set_xscale("log")
    ax.set_xlabel("seconds (log)")
    ax.set_ylabel("objective")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_solver_bars(rows: list[dict], ax: Axes | None = None) -> Axes:
    """Objective (bars) and seconds (dots, right axis, log) per solver. ``rows``: dicts with
    ``solver``, ``objective``, ``seconds`` and optionally ``bound``."""
    ax = ax or plt.subplots(figsize=(7, 4))[1]
    names = [row["solver"] for row in rows]
    objective = [row["objective"] if row["objective"] is not None else 0 for row in rows]
    ax.bar(names, objective, color="tab:blue", alpha=0.8, label="objective")
    for index, row in enumerate(rows):
        if row.get("bound") is not None:
            ax.hlines(row["bound"], index - 0.4, index + 0.4, colors="black", linestyles=":",
                      label="bound" if index == 0 else None)
    ax.set_ylabel("objective")
    twin = ax.twinx()
    twin.plot(names, [max(row["seconds"], 1e-4) for row in rows], "o", color="tab:red",
              label="seconds")
    twin.set_yscale("log")
    twin.set_ylabel("seconds (log)")
    ax.legend(loc="upper left", fontsize=8)
    twin.legend(loc="upper right", fontsize=8)
    return ax
