"""Floor plans from CAD: closed polylines, lines and circles of a DXF file, per layer (ezdxf).

A study names the layers it uses:

    environment:
      dxf: plan.dxf
      units: mm
      layers:
        walls: {height: 3.0}                  # role "walls" (from the name)
        furniture: {height: 1.2, role: obstacles}

On a ``walls`` layer the largest closed outline is the boundary (its height the wall height);
every other entity on it becomes an interior wall. On an ``obstacles`` layer every closed
polyline and circle is an obstacle prism; lines and open polylines become thin walls
``thickness`` metres wide. Coordinates are scaled to metres by ``units``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from camplan.environment.spec import DxfLayerSpec, ObstacleSpec
from camplan.errors import StudyError

#: Metres per drawing unit.
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
#: Segments used to approximate a circle.
CIRCLE_SEGMENTS = 64


@dataclass(frozen=True)
class DxfPlan:
    """What a DXF floor plan contributes: boundary (metres), wall height, obstacles."""

    boundary: list[tuple[float, float]]
    wall_height: float
    obstacles: list[ObstacleSpec]


def _shapes(entities, scale: float) -> tuple[list[Polygon], list[LineString]]:
    """Closed outlines (polygons) and open paths (lines) of a layer's entities, in metres."""
    closed, open_paths = [], []
    for entity in entities:
        kind = entity.dxftype()
        if kind == "LWPOLYLINE":
            points = [(x * scale, y * scale) for x, y in entity.get_points("xy")]
            (closed if entity.closed else open_paths).append(points)
        elif kind == "POLYLINE":
            points = [(v.dxf.location.x * scale, v.dxf.location.y * scale)
                      for v in entity.vertices]
            (closed if entity.is_closed else open_paths).append(points)
        elif kind == "LINE":
            open_paths.append([(entity.dxf.start.x * scale, entity.dxf.start.y * scale),
                               (entity.dxf.end.x * scale, entity.dxf.end.y * scale)])
        elif kind == "CIRCLE":
            centre, radius = entity.dxf.center, entity.dxf.radius * scale
            angle = 2 * np.pi * np.arange(CIRCLE_SEGMENTS) / CIRCLE_SEGMENTS
            closed.append(list(zip(centre.x * scale + radius * np.cos(angle),
                                   centre.y * scale + radius * np.sin(angle), strict=True)))
    polygons = [Polygon(points) for points in closed if len(points) >= 3]
    lines = [LineString(points) for points in open_paths if len(points) >= 2]
    return polygons, lines


def read_dxf(path: Path, layers: dict[str, DxfLayerSpec], units: str) -> DxfPlan:
    """Read the named layers of a DXF file; errors are one-line ``StudyError``s."""
    import ezdxf

    if not path.is_file():
        raise StudyError(f"DXF file not found: {path}", field="environment.dxf")
    try:
        document = ezdxf.readfile(path)
    except (OSError, ezdxf.DXFError) as error:
        raise StudyError(f"DXF file failed to load ({error})", field="environment.dxf") from None
    scale = UNIT_SCALE[units]
    modelspace = document.modelspace()
    boundary, wall_height, obstacles = None, None, []
    for name, layer in layers.items():
        where = f"environment.layers.{name}"
        polygons, lines = _shapes(modelspace.query(f'*[layer=="{name}"]'), scale)
        if not polygons and not lines:
            raise StudyError(f"layer {name!r} has no closed polyline, line or circle",
                             field=where)
        for index, polygon in enumerate(polygons):
            if not polygon.is_valid:
                raise StudyError(f"outline {index} of layer {name!r} is not a valid polygon",
                                 field=where)
        if layer.kind(name) == "walls":
            if not polygons:
                raise StudyError(f"walls layer {name!r} has no closed outline for the "
                                 "boundary", field=where)
            if boundary is not None:
                raise StudyError("only one walls layer may give the boundary", field=where)
            outer = max(polygons, key=lambda p: p.area)
            boundary = list(outer.exterior.coords)[:-1]
            wall_height = layer.height
            polygons = [p for p in polygons if p is not outer]
        thin = [line.buffer(layer.thickness / 2, cap_style="flat") for line in lines]
        # interior walls drawn as lines may run into the outer wall: keep what is inside
        for index, shape in enumerate([*polygons, *thin]):
            if boundary is not None:
                shape = shape.intersection(Polygon(boundary))
            for piece in getattr(shape, "geoms", [shape]):
                if isinstance(piece, Polygon) and piece.area > 1e-9:
                    obstacles.append(ObstacleSpec(
                        polygon=list(shapely.normalize(piece).exterior.coords)[:-1],
                        height=layer.height, base=layer.base, name=f"{name} {index}"))
    if boundary is None:
        raise StudyError("no walls layer gave a boundary (name one 'walls' or set "
                         "role: walls)", field="environment.layers")
    return DxfPlan(boundary, wall_height, obstacles)
