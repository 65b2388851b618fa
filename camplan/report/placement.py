"""Placement files (YAML): the cameras a user installs, readable back for evaluation.

Each camera has its candidate id (when it came from the study's candidates), its type, its
position in metres and its yaw and pitch in degrees:

    study: room10
    solver: bip
    cameras:
      - {candidate: 12, type: fire-i, position: [0.05, 1.5, 1.5], yaw_deg: 11.25, pitch_deg: 0}

A camera without ``candidate`` is taken as given (any pose), so hand-made layouts can be
evaluated too.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from camplan.atomic import write_text
from camplan.cameras import CandidateTable
from camplan.errors import StudyError
from camplan.study import Study
from camplan.yamlfile import read_yaml

#: Largest mismatch (metres / degrees) tolerated between a candidate and the pose written
#: beside its id (the file rounds to 0.1 mm and 0.001°).
POSE_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Placement:
    """Cameras read from a placement file: ``cameras`` (a CandidateTable) and, per camera,
    its ``candidate`` id in the study (-1 for a camera given only by its pose), and the
    ``warnings`` (one line each) the file deserves."""

    cameras: CandidateTable
    candidate: np.ndarray
    warnings: tuple[str, ...] = ()

    @property
    def all_candidates(self) -> bool:
        return bool(np.all(self.candidate >= 0))


def placement_document(study: Study, chosen: np.ndarray, extra: dict | None = None) -> dict:
    """The YAML document of candidates ``chosen`` of ``study`` (plus ``extra`` header fields)."""
    candidates = study.candidates
    cameras = []
    for index in np.asarray(chosen, dtype=np.int64):
        cameras.append({
            "candidate": int(index),
            "type": candidates.camera_types[candidates.type[index]].name,
            "position": [round(float(v), 4) for v in candidates.position[index]],
            "yaw_deg": round(float(np.degrees(candidates.yaw[index])), 3),
            "pitch_deg": round(float(np.degrees(candidates.pitch[index])), 3),
            "location": int(candidates.location[index]),
        })
    return {"study": study.name, **(extra or {}), "cameras": cameras}


def write_placement(path: str | Path, study: Study, chosen: np.ndarray,
                    extra: dict | None = None) -> Path:
    """Write the placement file atomically."""
    text = yaml.safe_dump(placement_document(study, chosen, extra), sort_keys=False,
                          allow_unicode=True, default_flow_style=None)
    return write_text(path, text)


#: Keys a camera entry may have (``location`` is written for reference and not read back).
CAMERA_KEYS = {"candidate", "type", "position", "yaw_deg", "pitch_deg", "location", "name"}
#: A hand-placed camera whose view is blocked this close (metres) is "facing a wall".
FACING_DISTANCE = 0.3


def _number_list(value: Any, length: int, field: str) -> np.ndarray:
    items = value if isinstance(value, list | tuple) else [value]
    if len(items) != length or not all(isinstance(v, int | float) and not isinstance(v, bool)
                                       for v in items):
        raise StudyError(f"expected {length} number{'s' if length > 1 else ''}, got "
                         f"{_shown(value)}", field=field)
    array = np.asarray(items, dtype=float)
    if not np.all(np.isfinite(array)):
        raise StudyError(f"expected {length} finite numbers, got {_shown(value)}", field=field)
    return array


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _candidate_row(camera: dict, where: str, candidates, types: dict, warn) -> tuple:
    candidate = camera["candidate"]
    if isinstance(candidate, bool) or not isinstance(candidate, int) or not (
            0 <= candidate < len(candidates)):
        raise StudyError(f"unknown candidate {_shown(candidate)} (the study has "
                         f"{len(candidates)}: 0–{len(candidates) - 1})",
                         field=f"{where}.candidate")
    if "position" in camera and np.abs(_number_list(camera["position"], 3, f"{where}.position")
                                       - candidates.position[candidate]).max() > POSE_TOLERANCE:
        raise StudyError(f"position does not match candidate {candidate}",
                         field=f"{where}.position")
    name = candidates.camera_types[candidates.type[candidate]].name
    if "type" in camera and camera["type"] != name:
        warn(f"{where}.type", f"{_shown(camera['type'])} contradicts candidate {candidate} "
                              f"(a {name!r}); the candidate's type is used")
    for key, value in (("yaw_deg", candidates.yaw[candidate]),
                       ("pitch_deg", candidates.pitch[candidate])):
        if key in camera:
            given = _number_list(camera[key], 1, f"{where}.{key}")[0]
            difference = (given - np.degrees(value) + 180) % 360 - 180
            if abs(difference) > POSE_TOLERANCE:
                warn(f"{where}.{key}", f"{given:g}° contradicts candidate {candidate} "
                                       f"({np.degrees(value):.3f}°); the candidate's pose is used")
    return (candidate, candidates.position[candidate], candidates.yaw[candidate],
            candidates.pitch[candidate], candidates.type[candidate])


def _pose_row(camera: dict, where: str, types: dict, warn) -> tuple:
    missing = [key for key in ("position", "yaw_deg", "type") if key not in camera]
    if missing:
        raise StudyError(f"a camera without a candidate id needs {', '.join(missing)}",
                         field=where)
    if not isinstance(camera["type"], str) or camera["type"] not in types:
        raise StudyError(f"unknown camera type {_shown(camera['type'])} (known: "
                         f"{', '.join(types)})", field=f"{where}.type")
    position = _number_list(camera["position"], 3, f"{where}.position")
    yaw_deg = _number_list(camera["yaw_deg"], 1, f"{where}.yaw_deg")[0]
    pitch_deg = _number_list(camera.get("pitch_deg", 0.0), 1, f"{where}.pitch_deg")[0]
    if abs(pitch_deg) > 90:
        warn(f"{where}.pitch_deg", f"{pitch_deg:g}° is beyond ±90° (the camera looks "
                                   f"backwards, upside down)")
    return (-1, position, np.mod(np.radians(yaw_deg), 2 * np.pi), np.radians(pitch_deg),
            types[camera["type"]])


def _hand_placed_warnings(study: Study, rows: list[tuple], warn) -> None:
    """Warn about hand-placed cameras outside free space or facing a wall."""
    hand = [(index, row) for index, row in enumerate(rows) if row[0] < 0]
    if not hand:
        return
    position = np.array([row[1] for _, row in hand]).reshape(-1, 3)
    yaw, pitch = np.array([row[2] for _, row in hand]), np.array([row[3] for _, row in hand])
    free = study.environment.contains(position)
    for (index, _), ok, point in zip(hand, free, position, strict=True):
        if not ok:
            inside_room = bool(study.environment.inside_boundary(point[None, :2])[0]
                               and 0 <= point[2] <= study.environment.wall_height)
            warn(f"cameras[{index}].position",
                 f"({', '.join(f'{v:g}' for v in point)}) is not in free space ("
                 f"{'inside an obstacle or mesh' if inside_room else 'outside the room'})")
    from camplan.visibility.backends import make_backend  # ray casting only when needed

    direction = np.column_stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw),
                                 np.sin(pitch)])
    blocked = make_backend("auto", study.environment.mesh).blocked(
        position, position + FACING_DISTANCE * direction)
    for (index, _), hit, ok in zip(hand, blocked, free, strict=True):
        if hit and ok:
            warn(f"cameras[{index}]", f"faces a wall or obstacle less than "
                                      f"{FACING_DISTANCE:g} m away")


def read_placement(path: str | Path, study: Study) -> Placement:
    """Read a placement file for ``study``; every problem is a one-line ``StudyError``.

    Suspicious but usable content (a file written for another study, a candidate listed
    twice — counted once —, a pose or type contradicting the candidate id, hand-placed
    cameras outside free space, facing a wall or pitched beyond ±90°) ends up in
    ``Placement.warnings``.
    """
    path = Path(path)
    document = read_yaml(path, "placement file")
    if not isinstance(document, dict) or not isinstance(document.get("cameras"), list):
        raise StudyError("a placement file needs a 'cameras' list", field="cameras",
                         path=str(path))
    if not document["cameras"]:
        raise StudyError("the list is empty; a placement needs at least one camera",
                         field="cameras", path=str(path))
    candidates, types = study.candidates, {t.name: i for i, t in enumerate(study.camera_types)}
    warnings: list[str] = []

    def warn(field: str, problem: str) -> None:
        warnings.append(str(StudyError(problem, field=field, path=str(path))))

    if "study" in document and document["study"] != study.name:
        warn("study", f"written for study {_shown(document['study'])}, evaluated on "
                      f"{study.name!r}")
    rows, seen = [], {}
    try:
        for index, camera in enumerate(document["cameras"]):
            where = f"cameras[{index}]"
            if not isinstance(camera, dict):
                raise StudyError("each camera is a mapping", field=where)
            unknown = sorted(set(camera) - CAMERA_KEYS)
            if unknown:
                raise StudyError(f"unknown field (known: {', '.join(sorted(CAMERA_KEYS))})",
                                 field=f"{where}.{unknown[0]}")
            if "candidate" in camera:
                row = _candidate_row(camera, where, candidates, types, warn)
                if row[0] in seen:
                    warn(f"{where}.candidate", f"candidate {row[0]} is already listed as "
                                               f"cameras[{seen[row[0]]}]; counted once")
                    continue
                seen[row[0]] = index
            else:
                row = _pose_row(camera, where, types, warn)
            rows.append(row)
    except StudyError as error:
        raise error.with_path(str(path)) from None
    _hand_placed_warnings(study, rows, warn)
    candidate = np.array([row[0] for row in rows], dtype=np.int64)
    cameras = CandidateTable(np.array([row[1] for row in rows]).reshape(-1, 3),
                             [row[2] for row in rows], [row[3] for row in rows],
                             [row[4] for row in rows], np.arange(len(rows)), study.camera_types)
    return Placement(cameras, candidate, tuple(warnings))
