"""Placements people use without camplan, to compare against (Tables 3.4–3.5).

* :func:`uniform_placement` — m cameras at regular intervals along the boundary, each aimed at
  the centre of the floor plan (the "most intuitive scheme" of §3.5.2);
* :func:`orientation_blind_study` — the same study with the target's pose ignored, as in
  orientation-blind planners ([28] in the dissertation): a sample counts as seen when it is in
  the field of view, within the depth of field and not hidden by the environment. Optimize on
  it, then judge the placement with pose by :func:`~camplan.evaluation.monte_carlo`.
"""

from __future__ import annotations

import numpy as np
import shapely

from camplan.cameras import CandidateTable
from camplan.study import Study


def uniform_placement(study: Study, m: int, camera_type: int = 0,
                      height: float | None = None, offset: float | None = None
                      ) -> CandidateTable:
    """``m`` cameras evenly spaced along the boundary (by arc length, starting half a step in),
    ``offset`` metres inside the wall, at ``height`` metres, aimed (yaw and pitch) at the
    boundary's centroid on the target plane. A camera whose spot is unusable (a corner, a
    doorway, inside a shelf) moves to the nearest usable spot along the wall.

    Height and offset default to the study's first wall mount (else the mean candidate height
    and 5 cm). Returns the cameras as a new :class:`CandidateTable` (not study candidates).
    """
    if m < 1:
        raise ValueError("m must be at least 1")
    walls = [mount for mount in study.spec.mounts if mount.kind == "wall"]
    if height is None:
        height = walls[0].height if walls else float(study.candidates.position[:, 2].mean())
    if offset is None:
        offset = walls[0].offset if walls else 0.05
    ring = np.asarray(study.environment.boundary.exterior.coords)  # counter-clockwise
    edges = np.diff(ring, axis=0)
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])

    def mount_point(arc: np.ndarray) -> np.ndarray:
        edge = np.clip(np.searchsorted(cumulative, arc, side="right") - 1, 0, len(edges) - 1)
        along = (arc - cumulative[edge]) / lengths[edge]
        inward = np.column_stack([-edges[edge, 1], edges[edge, 0]]) / lengths[edge, None]
        return ring[edge] + along[:, None] * edges[edge] + offset * inward

    # Every centimetre of wall where a camera can hang (not in a corner, a doorway or an
    # obstacle); each camera takes the usable spot nearest its regular position.
    fine = np.arange(0.0, cumulative[-1], 0.01)
    fine_xy = mount_point(fine)
    usable = study.environment.contains(np.column_stack([fine_xy, np.full(len(fine), height)]))
    if study.environment.openings:
        doors = shapely.union_all(study.environment.openings)
        usable &= shapely.distance(shapely.points(fine_xy), doors) > offset + 1e-6
    if not usable.any():
        raise ValueError("no free spot along the boundary for a uniform placement")
    fine, fine_xy = fine[usable], fine_xy[usable]
    wanted = (np.arange(m) + 0.5) * cumulative[-1] / m
    gap = np.abs(fine[None, :] - wanted[:, None])
    gap = np.minimum(gap, cumulative[-1] - gap)  # the perimeter is a loop
    xy = fine_xy[np.argmin(gap, axis=1)]
    centre = np.asarray(study.environment.boundary.centroid.coords[0])
    to_centre = centre - xy
    yaw = np.mod(np.arctan2(to_centre[:, 1], to_centre[:, 0]), 2 * np.pi)
    drop = float(study.spec.targets.height) - height
    pitch = np.arctan2(drop, np.hypot(to_centre[:, 0], to_centre[:, 1]))
    positions = np.column_stack([xy, np.full(m, height)])
    return CandidateTable(positions, yaw, pitch, np.full(m, camera_type), np.arange(m),
                          study.camera_types)


def orientation_blind_study(study: Study) -> Study:
    """``study`` with the target pose ignored: angle of view 360°, one orientation, no mutual
    occlusion and no resolution threshold (an orientation-blind planner sees points)."""
    targets = study.spec.targets.model_copy(update={
        "angle_of_view_deg": 360.0, "orientations": 1, "occlusion": None,
        "min_pixels": None, "dori": None, "min_density": None, "traffic": None})
    spec = study.spec.model_copy(update={"targets": targets,
                                         "name": f"{study.name} (orientation-blind)"})
    base_dir = study.path.parent if study.path is not None else "."
    return Study.from_spec(spec, base_dir, name=spec.name, path=study.path)
