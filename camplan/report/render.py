"""3D scene export: the environment and the cameras with their view frusta, as glTF (trimesh).

Every part carries a glTF PBR material: walls, obstacles and furniture opaque in their own
greys and tints, each camera's frustum translucent (alpha blending, double-sided) in the
camera's colour. A frustum is clipped where the view stops: its far surface is a grid of rays
from the camera through its image, each ending at the first wall, obstacle, floor or ceiling
it meets (the same Embree scene as the visibility matrix) or at the frustum depth.
The scene opens in any glTF viewer (Blender, three.js editor, online viewers).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from trimesh.visual.material import PBRMaterial

from camplan.atomic import atomic_path
from camplan.cameras import CandidateTable, camera_axes
from camplan.environment import Environment
from camplan.report.views import RayCaster, surface_kinds

#: Opacity of the frusta (glTF alpha, 0–1).
FRUSTUM_ALPHA = 0.3
#: Rays across and down the image that shape a clipped frustum's far surface.
FRUSTUM_GRID = (24, 18)

_PALETTE = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40],
                     [148, 103, 189], [140, 86, 75], [227, 119, 194], [127, 127, 127],
                     [188, 189, 34], [23, 190, 207]], dtype=np.uint8)


def frustum_mesh(cameras: CandidateTable, index: int, depth: float) -> trimesh.Trimesh:
    """The view pyramid of camera ``index``: apex at its centre, base the image rectangle at
    ``depth`` metres along the optical axis (metres, world frame)."""
    forward, right, up = (axis[index] for axis in camera_axes(cameras.yaw, cameras.pitch))
    half_x = cameras.width[index] / 2 / cameras.fx[index] * depth
    half_y = cameras.height[index] / 2 / cameras.fy[index] * depth
    apex = cameras.position[index]
    centre = apex + depth * forward
    corners = [centre + sx * half_x * right + sy * half_y * up
               for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    vertices = np.vstack([apex, *corners])
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [1, 3, 2], [1, 4, 3]])
    return trimesh.Trimesh(vertices, faces, process=False)


def clipped_frustum_mesh(caster: RayCaster, cameras: CandidateTable, index: int,
                         depth: float, grid: tuple[int, int] = FRUSTUM_GRID) -> trimesh.Trimesh:
    """The view volume of camera ``index``: apex at its centre, far surface a ``grid`` of rays
    through the image rectangle, each ``depth`` metres long or shorter where it meets a
    surface first (metres, world frame)."""
    forward, right, up = (axis[index] for axis in camera_axes(cameras.yaw, cameras.pitch))
    columns, rows = grid
    x = np.linspace(-1, 1, columns) * cameras.width[index] / 2 / cameras.fx[index]
    y = np.linspace(1, -1, rows) * cameras.height[index] / 2 / cameras.fy[index]
    gx, gy = np.meshgrid(x, y)
    rays = forward + gx.reshape(-1, 1) * right + gy.reshape(-1, 1) * up
    length = depth * np.linalg.norm(rays, axis=1)  # the image plane at ``depth`` is flat
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    apex = cameras.position[index]
    hit, _, _, _ = caster.cast(np.broadcast_to(apex, rays.shape), rays)
    far = apex + rays * np.minimum(hit, length)[:, None]
    vertices = np.vstack([apex, far])
    grid_id = 1 + np.arange(rows * columns).reshape(rows, columns)
    a, b = grid_id[:-1, :-1].ravel(), grid_id[:-1, 1:].ravel()
    c, d = grid_id[1:, 1:].ravel(), grid_id[1:, :-1].ravel()
    surface = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    border = np.concatenate([grid_id[0, :], grid_id[1:, -1], grid_id[-1, -2::-1],
                             grid_id[-2:0:-1, 0]])
    sides = np.column_stack([np.zeros(len(border), dtype=int), np.roll(border, -1), border])
    return trimesh.Trimesh(vertices, np.vstack([surface, sides]), process=False)


def _material(name: str, rgb, alpha: float = 1.0) -> PBRMaterial:
    colour = [*(np.asarray(rgb, dtype=float) / 255), alpha]
    return PBRMaterial(name=name, baseColorFactor=colour, metallicFactor=0.0,
                       roughnessFactor=0.9, alphaMode="BLEND" if alpha < 1 else "OPAQUE",
                       doubleSided=alpha < 1)


def _with_material(mesh: trimesh.Trimesh, material: PBRMaterial) -> trimesh.Trimesh:
    mesh.visual = trimesh.visual.TextureVisuals(material=material)
    return mesh


_SURFACE_RGB = {"walls": (200, 196, 188), "obstacles": (140, 115, 100),
                "furniture": (115, 140, 180)}


def scene(environment: Environment, cameras: CandidateTable,
          frustum_depth: float | None = None) -> trimesh.Scene:
    """A trimesh scene: floor, walls, obstacles and furniture (opaque materials), each camera
    as a small box and its frustum clipped by the environment (translucent, one colour per
    camera). ``frustum_depth`` defaults to the smaller of the camera's d_max and the floor's
    diagonal (metres): the clipping, not the depth, ends most frusta."""
    xmin, ymin, xmax, ymax = environment.bounds
    size = float(np.hypot(xmax - xmin, ymax - ymin))
    result = trimesh.Scene()
    floor = trimesh.creation.box(extents=[xmax - xmin, ymax - ymin, 0.02])
    floor.apply_translation([(xmin + xmax) / 2, (ymin + ymax) / 2, -0.01])
    result.add_geometry(_with_material(floor, _material("floor", (235, 235, 235))),
                        geom_name="floor")
    kinds = surface_kinds(environment)
    for kind, name in enumerate(_SURFACE_RGB):
        faces = np.flatnonzero(kinds == kind)
        if faces.size:
            part = environment.mesh.submesh([faces], append=True)
            result.add_geometry(_with_material(part, _material(name, _SURFACE_RGB[name])),
                                geom_name=name)
    caster = RayCaster(environment)
    for index in range(len(cameras)):
        colour = _PALETTE[index % len(_PALETTE)]
        depth = frustum_depth or float(min(cameras.d_max[index], size))
        frustum = clipped_frustum_mesh(caster, cameras, index, depth)
        result.add_geometry(_with_material(frustum, _material(
            f"camera {index + 1} frustum", colour, FRUSTUM_ALPHA)),
            geom_name=f"camera {index + 1} frustum")
        body = trimesh.creation.box(extents=[0.16, 0.1, 0.1])
        forward, right, up = (axis[index] for axis in camera_axes(cameras.yaw, cameras.pitch))
        transform = np.eye(4)
        transform[:3, :3] = np.column_stack([forward, -right, up])
        transform[:3, 3] = cameras.position[index]
        body.apply_transform(transform)
        result.add_geometry(_with_material(body, _material(f"camera {index + 1}", colour)),
                            geom_name=f"camera {index + 1}")
    return result


def export_glb(path: str | Path, environment: Environment, cameras: CandidateTable,
               frustum_depth: float | None = None) -> Path:
    """Write the scene as binary glTF (``.glb``) atomically."""
    data = scene(environment, cameras, frustum_depth).export(file_type="glb")
    with atomic_path(path) as temporary:
        Path(temporary).write_bytes(data)
    return Path(path)
