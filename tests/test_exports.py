"""Exports (issue 17, item 5): DXF round trip, CSV, GeoJSON against its schema, glTF."""

from __future__ import annotations

import csv
import json
import struct
from pathlib import Path

import ezdxf
import jsonschema
import numpy as np
import pytest
import shapely
import trimesh

from camplan import load_study
from camplan.report.exports import (
    LAYERS,
    SCHEMA_FILE,
    camera_rows,
    geojson,
    to_lonlat,
    view_wedges,
    write_csv,
    write_dxf,
    write_geojson,
)
from camplan.report.render import export_glb
from camplan.report.spec import GeoreferenceSpec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def office():
    study = load_study(ROOT / "environments" / "office_mesh.yaml")
    rows = np.array([0, 37, 101, 250, 377, 512])
    cameras = study.candidates.subset(rows)
    wedges = view_wedges(study.environment, cameras, np.full(len(rows), 8.0))
    return study, cameras, rows, wedges


def test_dxf_opens_and_round_trips_the_positions(office, tmp_path: Path) -> None:
    study, cameras, rows, wedges = office
    table = camera_rows(cameras, rows)
    path = write_dxf(tmp_path / "cameras.dxf", study.environment, table, wedges)
    document = ezdxf.readfile(path)
    assert document.header["$INSUNITS"] == 6
    assert set(LAYERS.values()) <= {layer.dxf.name for layer in document.layers}
    space = document.modelspace()
    points = np.array([p.dxf.location for p in space.query(
        f'POINT[layer=="{LAYERS["cameras"]}"]')])
    assert points == pytest.approx(cameras.position, abs=1e-4)
    wedge_lines = space.query(f'LWPOLYLINE[layer=="{LAYERS["wedges"]}"]')
    assert len(wedge_lines) == sum(len(getattr(w, "geoms", [w])) for w in wedges)
    first = shapely.Polygon([v[:2] for v in wedge_lines[0].get_points()])
    assert first.area == pytest.approx(wedges[0].area, rel=1e-6)
    labels = [t.dxf.text for t in space.query(f'TEXT[layer=="{LAYERS["labels"]}"]')]
    assert labels[0].startswith("C1 ") and len(labels) == len(rows)


def test_wedges_stay_inside_the_walls(office) -> None:
    study, cameras, _, wedges = office
    boundary = study.environment.boundary.buffer(1e-6)
    assert all(boundary.covers(w) for w in wedges)
    hfov = 2 * np.arctan(cameras.width / 2 / cameras.fx)
    assert all(w.area <= 0.5 * 64 * h + 1e-6 for w, h in zip(wedges, hfov, strict=True))


def test_csv_has_one_row_per_camera(office, tmp_path: Path) -> None:
    _, cameras, rows, _ = office
    path = write_csv(tmp_path / "c.csv", camera_rows(cameras, rows), np.arange(len(rows)))
    read = list(csv.DictReader(path.open()))
    assert [int(r["candidate"]) for r in read] == rows.tolist()
    assert np.array([[float(r[k]) for k in ("x_m", "y_m", "z_m")] for r in read]) == \
        pytest.approx(cameras.position, abs=1e-4)
    assert float(read[0]["yaw_deg"]) == pytest.approx(np.degrees(cameras.yaw[0]), abs=1e-3)


@pytest.mark.parametrize("georeference", [None, GeoreferenceSpec(lon=4.9, lat=52.37,
                                                                  rotation_deg=30)])
def test_geojson_validates_against_its_schema(office, tmp_path: Path, georeference) -> None:
    _, cameras, rows, wedges = office
    document = geojson(camera_rows(cameras, rows), wedges, None, georeference)
    path = write_geojson(tmp_path / "c.geojson", document)
    loaded = json.loads(path.read_text())
    jsonschema.validate(loaded, json.loads(SCHEMA_FILE.read_text()))
    points = [f for f in loaded["features"] if f["geometry"]["type"] == "Point"]
    polygons = [f for f in loaded["features"] if f["geometry"]["type"] == "Polygon"]
    assert len(points) == len(rows) and len(polygons) >= len(rows)
    for feature in polygons:  # RFC 7946 §3.1.6: closed rings, exterior counter-clockwise
        ring = feature["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1]
        assert shapely.LinearRing(ring).is_ccw
    if georeference is None:
        assert points[0]["geometry"]["coordinates"] == pytest.approx(
            cameras.position[0, :2].tolist(), abs=1e-4)
    else:
        lon, lat = points[0]["geometry"]["coordinates"]
        assert abs(lon - 4.9) < 0.001 and abs(lat - 52.37) < 0.001


def test_schema_rejects_what_is_not_geojson() -> None:
    schema = json.loads(SCHEMA_FILE.read_text())
    bad = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon",
                                                           "coordinates": [[[0, 0], [1, 0]]]}}]}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)


def test_georeference_distances() -> None:
    spec = GeoreferenceSpec(lon=0.0, lat=45.0, rotation_deg=90)
    lonlat = to_lonlat(np.array([[0.0, 0.0], [100.0, 0.0]]), spec)
    # +x turned 90° from east is north: 100 m north is 100 / R radians of latitude
    assert lonlat[1, 0] == pytest.approx(0.0, abs=1e-12)
    assert lonlat[1, 1] - 45.0 == pytest.approx(np.degrees(100 / 6_378_137.0))


def _gltf_json(path: Path) -> dict:
    data = path.read_bytes()
    length = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20:20 + length])


def test_gltf_has_materials_and_frusta_clipped_by_the_walls(tmp_path: Path) -> None:
    study = load_study(ROOT / "environments" / "room10.yaml")
    cameras = study.candidates.subset(np.array([3, 100, 200]))
    path = export_glb(tmp_path / "scene.glb", study.environment, cameras, frustum_depth=40.0)
    materials = {m["name"]: m for m in _gltf_json(path)["materials"]}
    frusta = [m for name, m in materials.items() if name.endswith("frustum")]
    assert len(frusta) == 3
    assert all(m["alphaMode"] == "BLEND" and m["doubleSided"] for m in frusta)
    assert all(m["pbrMetallicRoughness"]["baseColorFactor"][3] < 1 for m in frusta)
    assert materials["walls"].get("alphaMode", "OPAQUE") == "OPAQUE"
    scene = trimesh.load(path)
    inside = study.environment.boundary.buffer(0.01)
    for name, geometry in scene.geometry.items():
        if name.endswith("frustum"):
            # 40 m frusta in a 10 m room: every vertex stops at a wall or the pillar
            vertices = scene.graph[name][0][:3, :3] @ geometry.vertices.T
            vertices = (vertices.T + scene.graph[name][0][:3, 3])
            assert shapely.contains_xy(inside, vertices[:, 0], vertices[:, 1]).all()
            assert vertices[:, 2].min() >= -1e-3 and vertices[:, 2].max() <= 3.0 + 1e-3
