"""Warnings for input that is legal but probably not what the user meant.

Each warning is one line ``FILE: FIELD: PROBLEM`` (like an error, but the run goes on); the
CLI prints them on stderr as ``camplan: warning: …`` and lists them in ``summary.json``.
`study_warnings` judges a loaded study, `problem_warnings` the optimisation it leads to.
Placement files are judged where they are read (`camplan.report.placement`).
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import MultiPoint, Polygon

from camplan.problems.columns import ColumnSource


def _line(path, field: str, problem: str) -> str:
    return ": ".join(part for part in (str(path) if path else "", field, problem) if part)


def _outside(shape, boundary: Polygon) -> str | None:
    """'wholly' / 'partly' when ``shape`` leaves the floor plan, else None."""
    if not shape.intersects(boundary):
        return "wholly"
    if shape.difference(boundary.buffer(1e-6)).area > 1e-9:
        return "partly"
    return None


def study_warnings(study) -> list[str]:
    """Suspicious parts of a loaded `Study`: regions or meshes outside the room, targets at or
    above the walls, mount positions dropped because they are not in free space, and a
    requirement asking each sample to be seen by more cameras than may be placed."""
    spec, environment, path = study.spec, study.environment, study.path
    warnings = []
    for index, region in enumerate(spec.targets.regions):
        where = _outside(Polygon(region.polygon), environment.boundary)
        if where:
            warnings.append(_line(path, f"targets.regions[{index}]",
                                  f"{where} outside the room; "
                                  f"{'nothing' if where == 'wholly' else 'only the inside'} "
                                  f"is sampled"))
    for index, mesh in enumerate(environment.extra_meshes):
        footprint = MultiPoint(mesh.vertices[:, :2]).convex_hull
        footprint = footprint if footprint.area > 0 else footprint.buffer(1e-6)
        where = _outside(footprint, environment.boundary)
        low, high = mesh.bounds[:, 2]
        if where:
            warnings.append(_line(path, f"environment.meshes[{index}]",
                                  f"{where} outside the room (check scale, translate, z_up)"))
        elif high < 0 or low > environment.wall_height:
            warnings.append(_line(path, f"environment.meshes[{index}]",
                                  f"lies below the floor or above the walls (z {low:.3g}–"
                                  f"{high:.3g} m; check scale, translate, z_up)"))
    if spec.targets.height >= environment.wall_height:
        warnings.append(_line(path, "targets.height",
                              f"{spec.targets.height:g} m is at or above the walls "
                              f"({environment.wall_height:g} m)"))
    for index, mount in enumerate(spec.mounts):
        if mount.kind == "points":
            points = np.asarray(mount.points, dtype=float).reshape(-1, 3)
            free = environment.contains(points)
            if not free.all():
                warnings.append(_line(path, f"mounts[{index}].points",
                                      f"{int((~free).sum())} of {len(points)} points are not "
                                      f"in free space (outside the room or inside an "
                                      f"obstacle) and are dropped"))
        if mount.height is not None and mount.height > environment.wall_height:
            warnings.append(_line(path, f"mounts[{index}].height",
                                  f"{mount.height:g} m is above the walls "
                                  f"({environment.wall_height:g} m); such positions are "
                                  f"dropped"))
    requirement = spec.requirement
    if requirement.cameras is not None and requirement.k > requirement.cameras:
        warnings.append(_line(path, "requirement.k",
                              f"k = {requirement.k} needs more cameras than the "
                              f"{requirement.cameras} allowed; no sample can be covered"))
    return warnings


def problem_warnings(problem, cameras: int | None, option: str = "--k") -> list[str]:
    """Suspicious optimisation settings: k above the number of cameras that may be placed
    (or that exist), a matrix with no nonzero (nothing can be seen), samples that no set of
    candidates sees k times."""
    warnings = []
    if problem.matrix.nnz == 0:
        warnings.append(_line("", "matrix", "no candidate sees any target sample (the matrix "
                                            "has no nonzero); every answer covers nothing"))
    if cameras is not None and problem.k > cameras:
        warnings.append(_line(option, "", f"k = {problem.k} is larger than the {cameras} "
                                          f"cameras allowed; no sample can be covered"))
    elif problem.k > problem.n_candidates:
        warnings.append(_line(option, "", f"k = {problem.k} is larger than the "
                                          f"{problem.n_candidates} candidates"))
    seen = (problem.matrix.row_counts() if isinstance(problem.matrix, ColumnSource)
            else np.asarray((problem.matrix > 0).sum(axis=1)).ravel())
    short = int((seen < problem.k).sum())
    if short and problem.matrix.nnz:
        warnings.append(_line("", "matrix", f"{short} of {problem.n_targets} target samples "
                                            f"are seen by fewer than k = {problem.k} "
                                            f"candidates"))
    return warnings


__all__ = ["problem_warnings", "study_warnings"]
