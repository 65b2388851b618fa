"""Floor-plan plots reusable from notebooks and the CLI (matplotlib)."""

from __future__ import annotations

from dataclasses import dataclass, field

import matplotlib.pyplot as plt
import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon as PolygonPatch
from matplotlib.patches import Rectangle
from shapely.geometry import Polygon

from camplan.cameras import CandidateTable
from camplan.environment import Environment
from camplan.report.dori import DoriMap, FloorGrid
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


def camera_label(cameras: CandidateTable, index: int) -> str:
    """Legend text of camera ``index``: number, type, mount height, yaw and tilt."""
    name = cameras.camera_types[cameras.type[index]].name
    return (f"{index + 1}: {name}, h {cameras.position[index, 2]:.2f} m, "
            f"yaw {np.degrees(cameras.yaw[index]):.0f}°, "
            f"tilt {np.degrees(cameras.pitch[index]):.0f}°")


def plot_placement(environment: Environment, cameras: CandidateTable, targets=None,
                   eta_map=None, ax: Axes | None = None, title: str | None = None,
                   footprints: bool | list = True, legend: bool = False,
                   reasons: OcclusionReasons | None = None) -> Axes:
    """Floor plan, the η heat map (a :class:`~camplan.evaluation.VisibilityMap`), each
    camera's footprint (outline in the camera's colour; ``footprints`` may be the shapes of
    :func:`camera_footprints`, already computed) and the cameras as arrows. With
    ``legend``, one legend names every camera (number, type, mount height, yaw/tilt, its
    footprint colour); ``reasons`` (:func:`occlusion_reasons`) hatches the floor cells the
    placement misses and says why."""
    ax = plot_floor_plan(environment, ax)
    if reasons is not None:
        plot_reasons(reasons, ax)
    if eta_map is not None:
        mesh = ax.pcolormesh(eta_map.x_edges, eta_map.y_edges, np.ma.masked_invalid(
            eta_map.eta).T, cmap="viridis", vmin=0, vmax=1, alpha=0.85, zorder=1)
        outline = _patch(environment.boundary, fill=False, edgecolor="none")
        ax.add_patch(outline)
        mesh.set_clip_path(outline)  # no heat outside the walls
        ax.figure.colorbar(mesh, ax=ax, shrink=0.8, label="η (Monte Carlo)")
    colours = plt.get_cmap("tab10")
    if footprints is not False and targets is not None and len(cameras):
        shapes = footprints if isinstance(footprints, list) else camera_footprints(
            environment, cameras, targets)
        for index, shape in enumerate(shapes):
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
    if legend and len(cameras):
        handles = [Line2D([], [], color=colours(i % 10), marker="o", linewidth=1.2,
                          label=camera_label(cameras, i)) for i in range(len(cameras))]
        if reasons is not None:
            handles += reason_handles(reasons)
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2,
                  fontsize=8, title="cameras (outline: footprint)", title_fontsize=8,
                  frameon=False)
    if title:
        ax.set_title(title)
    return ax


#: Why a floor cell is missed, in the order ties are broken; hatch and colour per reason.
REASONS = ("obstacle", "furniture", "wall", "angle", "resolution", "out of view")
_REASON_STYLE = {"obstacle": ("////", "tab:brown"), "furniture": ("\\\\\\\\", "tab:purple"),
                 "wall": ("xxxx", "black"), "angle": ("----", "tab:orange"),
                 "resolution": ("....", "tab:blue"), "out of view": ("", "0.6")}


@dataclass
class OcclusionReasons:
    """Per floor cell of ``grid``: ``missed`` (P,) the fraction of its target samples seen by
    fewer than ``k`` cameras at the required density, and ``reason`` (P,) an index into
    :data:`REASONS` (−1 where nothing is missed); ``obstacles`` names the obstacles that hide
    the cells marked "obstacle"."""

    grid: FloorGrid
    missed: np.ndarray
    reason: np.ndarray
    k: int
    obstacles: list[str] = field(default_factory=list)


def occlusion_reasons(environment: Environment, cameras: CandidateTable, dori: DoriMap,
                      min_density: float) -> OcclusionReasons:
    """Why the placement misses what it misses. For each grid target sample (``dori``'s) seen
    by fewer than k cameras at ``min_density`` px/m, every camera that has the spot in its field
    of view and depth of field gives the first reason it fails: its line of sight ends on an
    obstacle, on furniture or on a wall (the first surface the ray hits, through the same
    Embree scene), the target faces away (angle of view), or it is too few pixels; cameras
    that do not frame the spot give "out of view". A sample's reason is the commonest among
    its cameras, a cell's the commonest among its missed samples."""
    from camplan.report.views import FURNITURE, OBSTACLE, WALL, RayCaster, obstacle_of_face
    from camplan.visibility import explain_pairs

    samples, m = dori.samples, len(cameras)
    positions = samples.positions
    covered = (dori.sample_density >= min_density).sum(axis=1) >= dori.k
    cam, pos = (a.ravel() for a in np.meshgrid(np.arange(m), np.arange(len(positions)),
                                                indexing="ij"))
    offset = positions[pos] - cameras.position[cam]
    distance = np.linalg.norm(offset, axis=1)
    hit, kind, _, face = RayCaster(environment).cast(cameras.position[cam],
                                                     offset / distance[:, None])
    blocker = np.full((m, len(positions)), -1)
    blocked = hit < distance - 1e-3
    code = np.full(8, REASONS.index("wall"))  # floor and ceiling count as walls
    code[[OBSTACLE, FURNITURE, WALL]] = [REASONS.index(n) for n in ("obstacle", "furniture",
                                                                    "wall")]
    blocker.ravel()[blocked] = code[kind[blocked]]
    missed_rows = np.flatnonzero(~covered)
    cam, tgt = (a.ravel() for a in np.meshgrid(np.arange(m), missed_rows, indexing="ij"))
    report = explain_pairs(cameras, samples, cam, tgt)
    pair_blocker = blocker[cam, samples.position_index[tgt]]
    why = np.select([~report.depth_of_field_and_fov, pair_blocker >= 0,
                     ~report.angle_of_view],
                    [REASONS.index("out of view"), pair_blocker, REASONS.index("angle")],
                    REASONS.index("resolution"))
    counts = np.zeros((len(samples), len(REASONS)))
    np.add.at(counts, (tgt, why), 1)
    framed = counts[:, :-1].sum(axis=1) > 0  # some camera frames it: ignore "out of view"
    counts[framed, -1] = 0
    sample_reason = np.argmax(counts, axis=1)
    per_cell = np.zeros((len(positions), len(REASONS)))
    np.add.at(per_cell, samples.position_index[missed_rows], np.eye(len(REASONS))[
        sample_reason[missed_rows]])
    missed = np.bincount(samples.position_index, weights=~covered,
                         minlength=len(positions)) / np.bincount(samples.position_index)
    reason = np.where(missed > 0, np.argmax(per_cell, axis=1), -1)
    # which obstacles hide the cells marked "obstacle", by name
    hider = np.full(len(face), -1)
    by_obstacle = blocked & (kind == OBSTACLE)
    hider[by_obstacle] = obstacle_of_face(environment)[face[by_obstacle]]
    marked = (reason == REASONS.index("obstacle")) & (missed >= 0.5)
    hiders = np.unique(hider.reshape(m, -1)[:, marked])
    names = [environment.obstacles[i].name for i in hiders[hiders >= 0]]
    return OcclusionReasons(dori.grid, missed, reason, dori.k, names)


def plot_reasons(reasons: OcclusionReasons, ax: Axes, threshold: float = 0.5) -> Axes:
    """Hatch the cells where at least ``threshold`` of the samples are missed, by reason (one
    hatched mesh per reason)."""
    grid = reasons.grid
    for index, name in enumerate(REASONS):
        marked = (reasons.reason == index) & (reasons.missed >= threshold)
        if not marked.any():
            continue
        hatch, colour = _REASON_STYLE[name]
        raster = np.ma.masked_invalid(grid.raster(np.where(marked, 1.0, np.nan)))
        mesh = ax.pcolor(grid.x_edges, grid.y_edges, raster.T, facecolor="none",
                         edgecolor=colour, linewidth=0, zorder=2)
        mesh.set_hatch(hatch)
    return ax


def reason_handles(reasons: OcclusionReasons) -> list:
    """Legend handles of the reasons present in ``reasons``."""
    present = set(np.unique(reasons.reason[reasons.missed >= 0.5]).tolist())
    handles = []
    for index, name in enumerate(REASONS):
        if index in present:
            hatch, colour = _REASON_STYLE[name]
            named = f" ({', '.join(reasons.obstacles)})" if name == "obstacle" and \
                reasons.obstacles else ""
            handles.append(Rectangle((0, 0), 1, 1, fill=False, hatch=hatch, edgecolor=colour,
                                     label=f"missed (< {reasons.k}×): {name}{named}"))
    return handles


def plot_dori(dori: DoriMap, environment: Environment, cameras: CandidateTable,
              ax: Axes | None = None, title: str | None = None) -> Axes:
    """DORI zones: floor cells coloured by the level k cameras reach, a legend with the share
    of the floor at each level, and the cameras."""
    from matplotlib.colors import ListedColormap

    ax = plot_floor_plan(environment, ax)
    scale = dori.scale
    raster = dori.grid.raster(dori.level.astype(float))
    ax.pcolormesh(dori.grid.x_edges, dori.grid.y_edges, np.ma.masked_invalid(raster).T,
                  cmap=ListedColormap(scale.colours), vmin=-0.5,
                  vmax=len(scale.colours) - 0.5, zorder=1)
    handles = [Rectangle((0, 0), 1, 1, color=scale.colours[i],
                         label=f"{label}: {dori.fractions[i]:.0%} of floor")
               for i, label in enumerate(scale.labels)][::-1]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7,
              title=f"{scale.title}, k = {dori.k}", title_fontsize=7, frameon=False)
    plot_placement(environment, cameras, ax=ax, footprints=False)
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
