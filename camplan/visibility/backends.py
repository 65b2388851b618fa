"""Environment-occlusion backends: exact segment tests between camera and target centres.

Both answer the same question for arrays of segments: does the segment from ``start`` to
``end`` meet any triangle of the environment? Segments are shortened by ``tolerance`` metres
at both ends, so a camera mounted on (or a few millimetres off) a wall, or a target centre
right beside an obstacle, is not reported as hidden by the surface it touches. The default
tolerance, 1 mm, is far below any discretization step and far above float32 round-off at
room scale.

Both ends are also nudged by the same fixed 0.1 mm offset in a generic direction. On regular
grids aligned with the walls, many lines of sight graze a face or pass exactly through an
edge; such a contact is physically ambiguous and the backends resolve it differently (Embree
misses an edge-on triangle, FCL reports the touch). After the nudge the segment either
crosses the solid or clears it by about 0.1 mm, which both backends see alike.
"""

from __future__ import annotations

import importlib.util
from typing import Protocol

import numpy as np
import trimesh

#: Metres cut from each end of a segment before it is tested (see the module docstring).
DEFAULT_TOLERANCE = 1e-3
#: Fixed offset (metres) applied to both ends of every segment (see the module docstring).
NUDGE = 1e-4 * np.array([0.5377, 0.3192, 0.7806]) / np.linalg.norm([0.5377, 0.3192, 0.7806])


class OcclusionBackend(Protocol):
    name: str

    def blocked(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """(n,) bool: segment start (n, 3) → end (n, 3), metres, meets the environment."""


def _shortened(start: np.ndarray, end: np.ndarray, tolerance: float):
    start = np.asarray(start, dtype=np.float64).reshape(-1, 3) + NUDGE
    end = np.asarray(end, dtype=np.float64).reshape(-1, 3) + NUDGE
    vector = end - start
    length = np.linalg.norm(vector, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = vector / length[:, None]
    usable = length > 2 * tolerance
    return start + tolerance * direction, direction, length - 2 * tolerance, usable


class EmbreeBackend:
    """Intel Embree through embreex: one ``OCCLUDED`` query per segment, with the segment's
    length as the ray's far distance. Coordinates are shifted to the mesh's bounding-box
    corner before the float32 conversion Embree needs, to keep precision."""

    name = "embree"

    def __init__(self, mesh: trimesh.Trimesh, tolerance: float = DEFAULT_TOLERANCE) -> None:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.tolerance = tolerance
        self._origin = mesh.bounds[0].astype(np.float64)
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene=self._scene,
                     vertices=(mesh.vertices - self._origin).astype(np.float32),
                     indices=np.asarray(mesh.faces, dtype=np.int32))

    def blocked(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        origin, direction, length, usable = _shortened(start, end, self.tolerance)
        result = np.zeros(len(origin), dtype=bool)
        rows = np.flatnonzero(usable)
        if rows.size:
            hit = self._scene.run((origin[rows] - self._origin).astype(np.float32),
                                  direction[rows].astype(np.float32),
                                  dists=length[rows].astype(np.float32), query="OCCLUDED")
            result[rows] = hit != -1
        return result


class FclBackend:
    """python-fcl: each segment becomes a degenerate triangle (start, end, end) collided with
    a bounding-volume hierarchy of the environment. FCL has no ray or batch query, so this
    loops over segments in Python (about 8 µs each); it is the independent reference for the
    Embree path."""

    name = "fcl"

    def __init__(self, mesh: trimesh.Trimesh, tolerance: float = DEFAULT_TOLERANCE) -> None:
        import fcl

        self._fcl = fcl
        self.tolerance = tolerance
        model = fcl.BVHModel()
        model.beginModel(len(mesh.vertices), len(mesh.faces))
        model.addSubModel(np.asarray(mesh.vertices, dtype=np.float64),
                          np.asarray(mesh.faces, dtype=np.int64))
        model.endModel()
        self._environment = fcl.CollisionObject(model, fcl.Transform())
        self._request = fcl.CollisionRequest()
        self._triangle = np.array([[0, 1, 2]])

    def blocked(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        fcl = self._fcl
        origin, direction, length, usable = _shortened(start, end, self.tolerance)
        far = origin + direction * length[:, None]
        result = np.zeros(len(origin), dtype=bool)
        for row in np.flatnonzero(usable):
            segment = fcl.BVHModel()
            segment.beginModel(3, 1)
            segment.addSubModel(np.array([origin[row], far[row], far[row]]), self._triangle)
            segment.endModel()
            result[row] = fcl.collide(fcl.CollisionObject(segment, fcl.Transform()),
                                      self._environment, self._request,
                                      fcl.CollisionResult()) > 0
        return result


_BACKENDS = {"embree": (EmbreeBackend, "embreex"), "fcl": (FclBackend, "fcl")}


def available_backends() -> list[str]:
    """Names of the occlusion backends whose package imports here."""
    return [name for name, (_, module) in _BACKENDS.items()
            if importlib.util.find_spec(module) is not None]


def backend_name(name: str) -> str:
    """The backend ``name`` stands for ("auto": embree when importable, else fcl), checked to
    exist and to be installed here."""
    usable = available_backends()
    if name == "auto":
        if not usable:
            raise RuntimeError("no occlusion backend: install embreex or python-fcl")
        name = usable[0]
    if name not in _BACKENDS:
        raise ValueError(f"unknown occlusion backend {name!r} (choose from auto, "
                         f"{', '.join(_BACKENDS)})")
    if name not in usable:
        raise RuntimeError(f"occlusion backend {name!r} needs the package "
                           f"{_BACKENDS[name][1]!r}, which is not installed")
    return name


def make_backend(name: str, mesh: trimesh.Trimesh,
                 tolerance: float = DEFAULT_TOLERANCE) -> OcclusionBackend:
    """Build backend ``name`` ("embree", "fcl" or "auto", see :func:`backend_name`)."""
    return _BACKENDS[backend_name(name)][0](mesh, tolerance)
