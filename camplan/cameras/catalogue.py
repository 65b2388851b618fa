"""The bundled camera catalogue (``catalogue.yaml``): generic camera types a study selects by
name instead of restating intrinsics.

An entry gives ``resolution`` (px), ``pixel_pitch_um``, a fixed ``focal_length_mm`` or a
varifocal ``focal_range_mm`` [min, max], a ``sensor`` format label, a ``description`` and a
``cost`` placeholder. :func:`expand` turns a study's camera type ``{name, catalogue,
[focal_length_mm], [cost], [depth_of_field]}`` into the fields of a
:class:`~camplan.cameras.spec.CameraTypeSpec` (focal length and pixel pitch).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import yaml

CATALOGUE_FILE = Path(__file__).with_name("catalogue.yaml")
#: Fields a study may set beside ``catalogue``.
ALLOWED = {"name", "catalogue", "focal_length_mm", "cost", "depth_of_field"}


@cache
def catalogue() -> dict[str, dict[str, Any]]:
    """Every bundled camera type by name (read once)."""
    return yaml.safe_load(CATALOGUE_FILE.read_text())


def focal_range(entry: dict[str, Any]) -> tuple[float, float]:
    """(min, max) focal length in mm of a catalogue entry (equal for a fixed lens)."""
    if "focal_range_mm" in entry:
        low, high = entry["focal_range_mm"]
        return float(low), float(high)
    return float(entry["focal_length_mm"]), float(entry["focal_length_mm"])


def expand(fields: dict[str, Any]) -> dict[str, Any]:
    """The camera-type fields of a study entry naming ``catalogue``. Raises ``ValueError``
    ("<field>: <problem>") for an unknown type, an extra intrinsics field or a focal length
    outside the lens' range."""
    name = fields["catalogue"]
    types = catalogue()
    if name not in types:
        raise ValueError(f"catalogue: unknown camera type {name!r} (known: "
                         f"{', '.join(sorted(types))})")
    extra = sorted(set(fields) - ALLOWED)
    if extra:
        raise ValueError(f"{extra[0]}: a catalogue type gives its own intrinsics; only "
                         f"{', '.join(sorted(ALLOWED - {'name', 'catalogue'}))} may be set")
    entry = types[name]
    low, high = focal_range(entry)
    focal = float(fields.get("focal_length_mm", low))
    if not low - 1e-9 <= focal <= high + 1e-9:
        raise ValueError(f"focal_length_mm: {focal:g} mm is outside {name}'s lens "
                         f"({low:g}–{high:g} mm)")
    expanded = {"name": fields.get("name", name), "catalogue": name,
                "resolution": tuple(entry["resolution"]),
                "pixel_pitch_um": float(entry["pixel_pitch_um"]), "focal_length_mm": focal,
                "cost": fields.get("cost", entry["cost"])}
    if "depth_of_field" in fields:
        expanded["depth_of_field"] = fields["depth_of_field"]
    return expanded
