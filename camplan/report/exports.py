"""Exports of a placement for the integrator's own tools: DXF (CAD), CSV and GeoJSON.

Every export holds, per camera, its number (1-based, as in the report), type, position
(metres), mount height, yaw and tilt (degrees), and two plan shapes:

* the *view wedge*: the horizontal field of view as a sector from the camera to the range at
  which a frontal target drops to the study's required pixel density (capped by the lens'
  depth of field and the plan's diagonal), cut by the room's boundary — what CAD plans of
  camera layouts draw;
* the *coverage*: the floor cells the camera really sees on the target plane (field of view,
  depth of field, resolution and a clear line of sight, :func:`camplan.report.camera_footprints`).

DXF: metres ($INSUNITS 6), layers ``CAMPLAN_CAMERAS`` (a POINT at each camera centre, z the
mount height, and a small circle), ``CAMPLAN_LABELS`` (TEXT), ``CAMPLAN_VIEW_WEDGES`` and
``CAMPLAN_COVERAGE`` (closed LWPOLYLINEs), ``CAMPLAN_PLAN`` (the boundary, for reference).
GeoJSON (RFC 7946): a FeatureCollection of Point (camera) and Polygon (wedge, coverage)
features; coordinates are local plan metres unless a georeference is given, then WGS 84
longitude/latitude from a local tangent plane at the origin (error well under a centimetre
over a building).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from camplan.atomic import atomic_path, write_text
from camplan.cameras import CandidateTable
from camplan.environment import Environment
from camplan.report.spec import GeoreferenceSpec

#: Layer names of the DXF export.
LAYERS = {"cameras": "CAMPLAN_CAMERAS", "labels": "CAMPLAN_LABELS",
          "wedges": "CAMPLAN_VIEW_WEDGES", "coverage": "CAMPLAN_COVERAGE",
          "plan": "CAMPLAN_PLAN"}
#: Points on the arc of a view wedge.
ARC_POINTS = 24
EARTH_RADIUS = 6_378_137.0  # metres, WGS 84 equatorial
SCHEMA_FILE = Path(__file__).with_name("schemas") / "geojson.schema.json"


def _per_camera(cameras: CandidateTable, attribute: str) -> np.ndarray:
    """(m,) a :class:`~camplan.cameras.CameraType` property for every camera."""
    return np.array([getattr(t, attribute) for t in cameras.camera_types])[cameras.type]


def view_wedges(environment: Environment, cameras: CandidateTable,
                ranges: np.ndarray) -> list[Polygon]:
    """One plan polygon per camera: the horizontal field of view out to ``ranges`` (m,) metres,
    cut by the boundary (possibly empty)."""
    hfov = _per_camera(cameras, "hfov")
    spread = np.linspace(-0.5, 0.5, ARC_POINTS)
    angles = cameras.yaw[:, None] + hfov[:, None] * spread[None, :]
    arc = cameras.position[:, None, :2] + ranges[:, None, None] * np.stack(
        [np.cos(angles), np.sin(angles)], axis=-1)
    rings = np.concatenate([cameras.position[:, None, :2], arc], axis=1)
    wedges = shapely.intersection(shapely.polygons(rings), environment.boundary)
    return [orient(w, 1.0) if isinstance(w, Polygon) else w for w in wedges]


def _polygons(shape) -> list[Polygon]:
    return [orient(p, 1.0) for p in getattr(shape, "geoms", [shape])
            if isinstance(p, Polygon) and not p.is_empty]


def camera_rows(cameras: CandidateTable, candidate: np.ndarray | None = None) -> list[dict]:
    """One plain dict per camera: number, candidate id, type, x/y/z (m), yaw/tilt and the
    horizontal and vertical fields of view (degrees), resolution."""
    hfov = np.degrees(_per_camera(cameras, "hfov"))
    vfov = np.degrees(_per_camera(cameras, "vfov"))
    rows = []
    for i in range(len(cameras)):
        x, y, z = (round(float(v), 4) for v in cameras.position[i])
        rows.append({"camera": i + 1,
                     "candidate": -1 if candidate is None else int(candidate[i]),
                     "type": cameras.camera_types[cameras.type[i]].name,
                     "x_m": x, "y_m": y, "z_m": z,
                     "yaw_deg": round(float(np.degrees(cameras.yaw[i])), 3),
                     "tilt_deg": round(float(np.degrees(cameras.pitch[i])), 3),
                     "hfov_deg": round(float(hfov[i]), 2), "vfov_deg": round(float(vfov[i]), 2),
                     "resolution": f"{int(cameras.width[i])}x{int(cameras.height[i])}"})
    return rows


def write_csv(path: str | Path, rows: list[dict], ranges: np.ndarray) -> Path:
    """The camera table as CSV (one header line), with each camera's ``range_m``."""
    buffer = io.StringIO()
    fields = [*rows[0].keys(), "range_m"] if rows else ["camera"]
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row, distance in zip(rows, ranges, strict=True):
        writer.writerow({**row, "range_m": round(float(distance), 3)})
    return write_text(path, buffer.getvalue())


def write_dxf(path: str | Path, environment: Environment, rows: list[dict],
              wedges: list, coverage: list | None = None) -> Path:
    """The DXF drawing (see the module docstring for its layers)."""
    import ezdxf

    document = ezdxf.new("R2010")
    document.header["$INSUNITS"] = 6  # metres
    for colour, key in enumerate(LAYERS.values(), start=1):
        document.layers.add(key, color=colour)
    space = document.modelspace()
    space.add_lwpolyline(list(environment.boundary.exterior.coords)[:-1], close=True,
                         dxfattribs={"layer": LAYERS["plan"]})
    for index, row in enumerate(rows):
        centre = (row["x_m"], row["y_m"], row["z_m"])
        space.add_point(centre, dxfattribs={"layer": LAYERS["cameras"]})
        space.add_circle(centre[:2], 0.1, dxfattribs={"layer": LAYERS["cameras"]})
        space.add_text(f"C{row['camera']} {row['type']} h{row['z_m']:.2f} "
                       f"yaw{row['yaw_deg']:.0f} tilt{row['tilt_deg']:.0f}",
                       height=0.15, dxfattribs={"layer": LAYERS["labels"]}).set_placement(
                           (centre[0] + 0.15, centre[1] + 0.15))
        for key, shapes in (("wedges", wedges), ("coverage", coverage)):
            if shapes is None:
                continue
            for piece in _polygons(shapes[index]):
                space.add_lwpolyline(list(piece.exterior.coords)[:-1], close=True,
                                     dxfattribs={"layer": LAYERS[key]})
    with atomic_path(path) as temporary:
        document.saveas(temporary)
    return Path(path)


def to_lonlat(xy: np.ndarray, georeference: GeoreferenceSpec) -> np.ndarray:
    """Plan metres (n, 2) → (n, 2) WGS 84 longitude, latitude in degrees (local tangent
    plane at the origin; the plan's +x axis ``rotation_deg`` counter-clockwise from east)."""
    turn = np.radians(georeference.rotation_deg)
    east = np.cos(turn) * xy[:, 0] - np.sin(turn) * xy[:, 1]
    north = np.sin(turn) * xy[:, 0] + np.cos(turn) * xy[:, 1]
    lat = georeference.lat + np.degrees(north / EARTH_RADIUS)
    lon = georeference.lon + np.degrees(east / (EARTH_RADIUS * np.cos(np.radians(
        georeference.lat))))
    return np.column_stack([lon, lat])


def geojson(rows: list[dict], wedges: list, coverage: list | None = None,
            georeference: GeoreferenceSpec | None = None) -> dict:
    """The placement as a GeoJSON FeatureCollection (a dict)."""
    def coordinates(xy) -> list:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        xy = to_lonlat(xy, georeference) if georeference is not None else xy
        return np.round(xy, 9 if georeference is not None else 4).tolist()

    features = []
    for index, row in enumerate(rows):
        features.append({"type": "Feature", "properties": {**row, "kind": "camera"},
                         "geometry": {"type": "Point",
                                      "coordinates": coordinates([row["x_m"], row["y_m"]])[0]}})
        for kind, shapes in (("view_wedge", wedges), ("coverage", coverage)):
            if shapes is None:
                continue
            for piece in _polygons(shapes[index]):
                rings = [coordinates(piece.exterior.coords)]
                rings += [coordinates(ring.coords) for ring in piece.interiors]
                features.append({"type": "Feature",
                                 "properties": {"camera": row["camera"], "kind": kind},
                                 "geometry": {"type": "Polygon", "coordinates": rings}})
    collection = {"type": "FeatureCollection", "features": features}
    # a foreign member (RFC 7946 §6.1) saying which coordinates these are
    collection["camplan:coordinates"] = ("WGS 84 lon/lat" if georeference is not None
                                         else "local plan metres (x, y)")
    return collection


def write_geojson(path: str | Path, document: dict) -> Path:
    return write_text(path, json.dumps(document, indent=1) + "\n")
