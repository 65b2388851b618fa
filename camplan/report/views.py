"""Each camera's own view: the environment ray-cast from the camera's pose and intrinsics.

One ray per pixel goes through the same Embree scene as the visibility matrix (embreex,
``INTERSECT`` queries, vectorised); the floor (z = 0) and the ceiling (z = wall height) are
analytic planes, since the environment mesh holds walls, obstacles and furniture only. The
image is shaded by surface kind (wall, obstacle, furniture, floor, ceiling), by the angle
between the ray and the surface, and by distance. On top go the target-plane samples the
visibility matrix says the camera sees, coloured by DORI level of their pixel density, and
a person-sized marker at the far edge of the camera's DORI range ("man relative size").

Image frame: ``width × height`` pixels, row 0 at the top; a pixel (row, col) looks along
forward + (x / f) right + (y / f) up with x = col + ½ − width/2 and y = height/2 − row − ½,
in the camera's own pixels after scaling its resolution down to ``width`` (see
:func:`view_frame`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camplan.cameras import CandidateTable, camera_axes, project
from camplan.environment import Environment

#: Surface kinds of :func:`surface_kinds` and of the rays' hits.
WALL, OBSTACLE, FURNITURE, FLOOR, CEILING, NOTHING = range(6)
KIND_NAMES = ("wall", "obstacle", "furniture", "floor", "ceiling", "nothing")
_KIND_RGB = np.array([[0.78, 0.74, 0.68], [0.55, 0.45, 0.40], [0.45, 0.55, 0.70],
                      [0.85, 0.85, 0.80], [0.95, 0.95, 0.95], [1.0, 1.0, 1.0]])

#: A person for the relative-size marker: width and height in metres.
PERSON_SIZE = (0.5, 1.8)


def surface_kinds(environment: Environment) -> np.ndarray:
    """(F,) kind per triangle of ``environment.mesh``: it concatenates the walls, then the
    obstacle prisms, then the loaded meshes (see :class:`~camplan.environment.Environment`)."""
    obstacle_faces = [len(o.mesh().faces) for o in environment.obstacles]
    furniture_faces = [len(m.faces) for m in environment.extra_meshes]
    walls = len(environment.mesh.faces) - sum(obstacle_faces) - sum(furniture_faces)
    return np.repeat([WALL, OBSTACLE, FURNITURE],
                     [walls, sum(obstacle_faces), sum(furniture_faces)]).astype(np.int8)


def obstacle_of_face(environment: Environment) -> np.ndarray:
    """(F,) index into ``environment.obstacles`` of each triangle of ``environment.mesh``
    (−1 for walls and loaded meshes), in the order of :func:`surface_kinds`."""
    counts = [len(o.mesh().faces) for o in environment.obstacles]
    index = np.full(len(environment.mesh.faces), -1, dtype=np.int64)
    first = int(np.sum(surface_kinds(environment) == WALL))
    index[first:first + sum(counts)] = np.repeat(np.arange(len(counts)), counts)
    return index


class RayCaster:
    """First hits of rays against an environment: its mesh through Embree, plus the floor and
    ceiling planes. Coordinates are shifted to the mesh's corner before Embree's float32."""

    def __init__(self, environment: Environment) -> None:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        mesh = environment.mesh
        self.environment = environment
        self.kinds = surface_kinds(environment)
        self.normals = np.asarray(mesh.face_normals)
        self._origin = mesh.bounds[0].astype(np.float64)
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene=self._scene, vertices=(mesh.vertices - self._origin).astype(
            np.float32), indices=np.asarray(mesh.faces, dtype=np.int32))

    def cast(self, origins: np.ndarray, directions: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For rays (n, 3) from ``origins`` along unit ``directions``: ``(distance, kind,
        normal, face)`` — metres to the first hit (inf for none), its surface kind (n,), the
        unit surface normal (n, 3) and the mesh triangle hit (n,; −1 for the floor, the ceiling
        or nothing)."""
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        n = len(origins)
        hit = self._scene.run((origins - self._origin).astype(np.float32),
                              directions.astype(np.float32), output=1)
        face = np.asarray(hit["primID"]).astype(np.int64)
        distance = np.where(face >= 0, np.asarray(hit["tfar"], dtype=np.float64), np.inf)
        kind = np.full(n, NOTHING, dtype=np.int8)
        normal = np.zeros((n, 3))
        kind[face >= 0] = self.kinds[face[face >= 0]]
        normal[face >= 0] = self.normals[face[face >= 0]]
        dz = directions[:, 2]
        for z, plane_kind in ((0.0, FLOOR), (self.environment.wall_height, CEILING)):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (z - origins[:, 2]) / dz
            nearer = (t > 0) & (t < distance)
            distance[nearer] = t[nearer]
            kind[nearer] = plane_kind
            normal[nearer] = [0.0, 0.0, 1.0]
            face[nearer] = -1
        return distance, kind, normal, face


@dataclass(frozen=True)
class ViewFrame:
    """The pixel grid of one camera's view: ``width × height`` pixels with focal lengths
    ``fx``, ``fy`` in these pixels (the camera's resolution scaled by ``scale``)."""

    width: int
    height: int
    fx: float
    fy: float
    scale: float

    def pixel_of(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) integer pixel of image coordinates x, y in the camera's *full-resolution*
        pixels from the image centre (as :func:`camplan.cameras.project` returns them)."""
        col = np.floor(np.asarray(x) * self.scale + self.width / 2).astype(np.int64)
        row = np.floor(self.height / 2 - np.asarray(y) * self.scale).astype(np.int64)
        return np.clip(row, 0, self.height - 1), np.clip(col, 0, self.width - 1)


def view_frame(cameras: CandidateTable, index: int, width: int = 320) -> ViewFrame:
    """The frame of camera ``index`` scaled to ``width`` pixels across (aspect kept)."""
    scale = width / float(cameras.width[index])
    height = max(1, round(float(cameras.height[index]) * scale))
    return ViewFrame(width, height, float(cameras.fx[index]) * scale,
                     float(cameras.fy[index]) * scale, scale)


@dataclass
class CameraView:
    """One camera's rendered view. ``distance`` (H, W): metres along each pixel's ray to the
    first surface; ``kind`` (H, W): the surface kind hit; ``rgb`` (H, W, 3) in [0, 1]."""

    frame: ViewFrame
    distance: np.ndarray
    kind: np.ndarray
    rgb: np.ndarray


def pixel_rays(cameras: CandidateTable, index: int, frame: ViewFrame) -> np.ndarray:
    """(H·W, 3) unit ray directions of every pixel of ``frame``, rows top to bottom."""
    forward, right, up = (axis[index] for axis in camera_axes(cameras.yaw, cameras.pitch))
    x = (np.arange(frame.width) + 0.5 - frame.width / 2) / frame.fx
    y = (frame.height / 2 - np.arange(frame.height) - 0.5) / frame.fy
    gx, gy = np.meshgrid(x, y)
    rays = forward + gx.reshape(-1, 1) * right + gy.reshape(-1, 1) * up
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


def render_view(caster: RayCaster, cameras: CandidateTable, index: int,
                width: int = 320) -> CameraView:
    """Ray-cast camera ``index``'s view (one ray per pixel) and shade it."""
    frame = view_frame(cameras, index, width)
    rays = pixel_rays(cameras, index, frame)
    origins = np.broadcast_to(cameras.position[index], rays.shape)
    distance, kind, normal, _ = caster.cast(origins, rays)
    facing = np.abs(np.einsum("ij,ij->i", normal, rays))
    span = max(np.ptp(caster.environment.mesh.bounds[:, :2], axis=0).max(), 1.0)
    fog = np.clip(np.where(np.isfinite(distance), distance, span) / span, 0, 1)
    shade = (0.45 + 0.55 * facing) * (1 - 0.35 * fog)
    rgb = _KIND_RGB[kind] * shade[:, None]
    shape = (frame.height, frame.width)
    return CameraView(frame, distance.reshape(shape), kind.reshape(shape),
                      np.clip(rgb, 0, 1).reshape(*shape, 3))


def range_at(cameras: CandidateTable, index: int, density: float) -> float:
    """Metres at which a frontal target on the optical axis drops to ``density`` px/m
    (ρ = f / d, with the smaller focal length in pixels), capped at the lens' d_max."""
    focal = min(float(cameras.fx[index]), float(cameras.fy[index]))
    return float(min(focal / density, cameras.d_max[index]))


def person_marker(cameras: CandidateTable, index: int, distance: float,
                  target_height: float) -> np.ndarray:
    """(4, 3) corners of a person-sized upright rectangle (:data:`PERSON_SIZE`) standing on
    the floor straight ahead of camera ``index``, its target-height point ``distance`` metres
    from the camera centre (metres, world frame)."""
    position = cameras.position[index]
    yaw = float(cameras.yaw[index])
    rise = position[2] - target_height
    ahead = np.sqrt(max(distance ** 2 - rise ** 2, 0.0))
    foot = position[:2] + ahead * np.array([np.cos(yaw), np.sin(yaw)])
    across = 0.5 * PERSON_SIZE[0] * np.array([np.sin(yaw), -np.cos(yaw)])
    tall = PERSON_SIZE[1]
    return np.array([[*(foot - across), 0.0], [*(foot + across), 0.0],
                     [*(foot + across), tall], [*(foot - across), tall]])


def project_to_frame(points: np.ndarray, cameras: CandidateTable, index: int,
                     frame: ViewFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Image coordinates (u, v) in ``frame`` pixels (u right, v down, origin top-left) and
    the depth (metres) of world points (n, 3) seen by camera ``index``."""
    x, y, depth = project(points, cameras.position[index], cameras.yaw[index],
                          cameras.pitch[index], cameras.fx[index], cameras.fy[index])
    return x * frame.scale + frame.width / 2, frame.height / 2 - y * frame.scale, depth


def save_view_png(path: str | Path, view: CameraView, cameras: CandidateTable, index: int,
                  seen_xyz: np.ndarray, seen_density: np.ndarray, levels, title: str,
                  required: float, target_height: float, caster: RayCaster) -> Path:
    """Write the view as a PNG: the shaded image, the seen target samples (n, 3) coloured by
    the DORI level of their density (px/m; ``levels`` a :class:`~camplan.report.dori.DoriScale`),
    and person markers ("man relative size") at the range where a frontal target drops to
    ``required`` px/m (always; dashed when a surface hides it) and to each level of
    ``levels`` (where it is in sight)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as PolygonPatch

    from camplan.atomic import atomic_path

    frame = view.frame
    figure, ax = plt.subplots(figsize=(6.4, 6.4 * frame.height / frame.width + 0.6))
    ax.imshow(view.rgb, extent=(0, frame.width, frame.height, 0), interpolation="nearest")
    if len(seen_xyz):
        u, v, _ = project_to_frame(seen_xyz, cameras, index, frame)
        level = levels.level_of(seen_density)
        ax.scatter(u, v, c=levels.colours[level], s=14, edgecolors="black", linewidths=0.3,
                   zorder=3)
    markers = [(f"{required:g} px/m", required, "tab:red", True)] + [
        (name, density, levels.colours[i + 1], False)
        for i, (name, density) in enumerate(zip(levels.names, levels.densities, strict=True))
        if not np.isclose(density, required)]
    for label, density, colour, always in markers:
        distance = range_at(cameras, index, density)
        corners = person_marker(cameras, index, distance, target_height)
        u, v, depth = project_to_frame(corners, cameras, index, frame)
        if not np.all(depth > 0):
            continue
        face = np.array([[*corners[:2].mean(axis=0)[:2], target_height]])
        hit, _, _, _ = caster.cast(cameras.position[index][None],
                                (face - cameras.position[index]) / distance)
        hidden = bool(hit[0] < distance - 1e-3)
        if hidden and not always:
            continue
        ax.add_patch(PolygonPatch(np.column_stack([u, v]), closed=True, fill=not hidden,
                                  facecolor=colour, alpha=0.8, edgecolor="black" if not hidden
                                  else colour, linestyle="--" if hidden else "-",
                                  linewidth=0.8, zorder=4))
        ax.annotate(f"{label} {distance:.1f} m" + (" (hidden)" if hidden else ""),
                    (float(u.mean()), float(v.min())), color="black", fontsize=6,
                    ha="center", va="bottom", zorder=5,
                    bbox={"boxstyle": "round,pad=0.1", "fc": "white", "alpha": 0.6,
                          "lw": 0})
    ax.set_xlim(0, frame.width)
    ax.set_ylim(frame.height, 0)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=100)
    plt.close(figure)
    return Path(path)


def write_views(study, cameras: CandidateTable, folder: str | Path, matrix=None,
                width: int = 320, edition: str = "2015") -> list[Path]:
    """Render every camera of ``cameras`` (placed in ``study``, a :class:`~camplan.study.Study`)
    to ``folder/camera_<n>.png``: the ray-cast view, one dot per target position the camera
    sees (by the visibility matrix ``matrix`` of the study's targets × these cameras with
    pixel-density values, built when not given) at its best density over orientations, and
    the person marker at the range of the study's required density."""
    from camplan.report.dori import DoriScale, required_density
    from camplan.visibility import visibility_matrix

    if matrix is None:
        matrix = visibility_matrix(study.environment, cameras, study.targets,
                                   values="density", progress=False).matrix
    matrix = matrix.tocsc()
    targets, scale, density = study.targets, DoriScale.of(edition), required_density(study)
    caster = RayCaster(study.environment)
    paths = []
    for index in range(len(cameras)):
        column = matrix[:, [index]].tocsc()
        best = np.zeros(targets.n_positions)
        np.maximum.at(best, targets.position_index[column.indices], column.data)
        seen = np.flatnonzero(best > 0)
        view = render_view(caster, cameras, index, width)
        paths.append(save_view_png(
            Path(folder) / f"camera_{index + 1}.png", view, cameras, index,
            targets.positions[seen], best[seen], scale,
            f"camera {index + 1} — dots: positions it sees, by {scale.title} level; "
            "people: range per level", density, float(targets.position[0, 2]), caster))
    return paths
