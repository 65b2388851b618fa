"""3D scene export: the environment and the cameras with their view frusta, as glTF (trimesh).

The scene opens in any glTF viewer (Blender, three.js editor, online viewers).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from camplan.atomic import atomic_path
from camplan.cameras import CandidateTable, camera_axes
from camplan.environment import Environment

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


def scene(environment: Environment, cameras: CandidateTable,
          frustum_depth: float | None = None) -> trimesh.Scene:
    """A trimesh scene: floor, walls and obstacles (grey), each camera as a small box and its
    frustum (translucent, one colour per camera). ``frustum_depth`` defaults to the smaller of
    the camera's d_max and a third of the floor's larger side (metres)."""
    xmin, ymin, xmax, ymax = environment.bounds
    size = max(xmax - xmin, ymax - ymin)
    result = trimesh.Scene()
    floor = trimesh.creation.box(extents=[xmax - xmin, ymax - ymin, 0.02])
    floor.apply_translation([(xmin + xmax) / 2, (ymin + ymax) / 2, -0.01])
    floor.visual.face_colors = [235, 235, 235, 255]
    result.add_geometry(floor, geom_name="floor")
    surfaces = environment.mesh.copy()
    surfaces.visual.face_colors = [150, 150, 150, 255]
    result.add_geometry(surfaces, geom_name="environment")
    for index in range(len(cameras)):
        colour = _PALETTE[index % len(_PALETTE)]
        depth = frustum_depth or float(min(cameras.d_max[index], size / 3))
        frustum = frustum_mesh(cameras, index, depth)
        frustum.visual.face_colors = [*colour, 90]
        result.add_geometry(frustum, geom_name=f"camera {index + 1} frustum")
        body = trimesh.creation.box(extents=[0.16, 0.1, 0.1])
        forward, right, up = (axis[index] for axis in camera_axes(cameras.yaw, cameras.pitch))
        transform = np.eye(4)
        transform[:3, :3] = np.column_stack([forward, -right, up])
        transform[:3, 3] = cameras.position[index]
        body.apply_transform(transform)
        body.visual.face_colors = [*colour, 255]
        result.add_geometry(body, geom_name=f"camera {index + 1}")
    return result


def export_glb(path: str | Path, environment: Environment, cameras: CandidateTable,
               frustum_depth: float | None = None) -> Path:
    """Write the scene as binary glTF (``.glb``) atomically."""
    data = scene(environment, cameras, frustum_depth).export(file_type="glb")
    with atomic_path(path) as temporary:
        Path(temporary).write_bytes(data)
    return Path(path)
