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

#: Largest mismatch (metres / degrees) tolerated between a candidate and the pose written
#: beside its id (the file rounds to 0.1 mm and 0.001°).
POSE_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Placement:
    """Cameras read from a placement file: ``cameras`` (a CandidateTable) and, per camera,
    its ``candidate`` id in the study (-1 for a camera given only by its pose)."""

    cameras: CandidateTable
    candidate: np.ndarray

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


def _number_list(value: Any, length: int, field: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise StudyError(f"expected {length} numbers", field=field) from None
    if array.size != length or not np.all(np.isfinite(array)):
        raise StudyError(f"expected {length} finite numbers", field=field)
    return array


def read_placement(path: str | Path, study: Study) -> Placement:
    """Read a placement file for ``study``; every problem is a one-line ``StudyError``."""
    path = Path(path)
    if not path.is_file():
        raise StudyError("placement file not found", path=str(path))
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise StudyError(f"invalid YAML ({getattr(error, 'problem', error)})",
                         path=str(path)) from None
    if not isinstance(document, dict) or not isinstance(document.get("cameras"), list):
        raise StudyError("a placement file needs a 'cameras' list", field="cameras",
                         path=str(path))
    candidates, types = study.candidates, {t.name: i for i, t in enumerate(study.camera_types)}
    rows = []
    try:
        for index, camera in enumerate(document["cameras"]):
            where = f"cameras[{index}]"
            if not isinstance(camera, dict):
                raise StudyError("each camera is a mapping", field=where)
            if "candidate" in camera:
                candidate = camera["candidate"]
                if not isinstance(candidate, int) or not 0 <= candidate < len(candidates):
                    raise StudyError(f"unknown candidate {candidate!r} (the study has "
                                     f"{len(candidates)}: 0–{len(candidates) - 1})",
                                     field=f"{where}.candidate")
                if "position" in camera and np.abs(_number_list(
                        camera["position"], 3, f"{where}.position")
                        - candidates.position[candidate]).max() > POSE_TOLERANCE:
                    raise StudyError(f"position does not match candidate {candidate}",
                                     field=f"{where}.position")
                rows.append((candidate, candidates.position[candidate],
                             candidates.yaw[candidate], candidates.pitch[candidate],
                             candidates.type[candidate]))
                continue
            missing = [key for key in ("position", "yaw_deg", "type") if key not in camera]
            if missing:
                raise StudyError(f"a camera without a candidate id needs {', '.join(missing)}",
                                 field=where)
            if camera["type"] not in types:
                raise StudyError(f"unknown camera type {camera['type']!r}",
                                 field=f"{where}.type")
            position = _number_list(camera["position"], 3, f"{where}.position")
            yaw = np.radians(_number_list(camera["yaw_deg"], 1, f"{where}.yaw_deg")[0])
            pitch = np.radians(_number_list(camera.get("pitch_deg", 0.0), 1,
                                            f"{where}.pitch_deg")[0])
            rows.append((-1, position, np.mod(yaw, 2 * np.pi), pitch, types[camera["type"]]))
    except StudyError as error:
        raise error.with_path(str(path)) from None
    candidate = np.array([row[0] for row in rows], dtype=np.int64)
    cameras = CandidateTable(np.array([row[1] for row in rows]).reshape(-1, 3),
                             [row[2] for row in rows], [row[3] for row in rows],
                             [row[4] for row in rows], np.arange(len(rows)), study.camera_types)
    return Placement(cameras, candidate)
