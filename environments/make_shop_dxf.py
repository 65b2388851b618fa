"""Write ``shop_floor.dxf``: a sample CAD floor plan for the ``shop_dxf`` study.

Layer ``walls``: the outer outline (a closed polyline) and an interior partition drawn as a
line. Layer ``shelves``: closed polylines. Layer ``columns``: circles. Layer ``notes``: text
that camplan ignores. Units are millimetres, as CAD drawings usually are. Run
``python environments/make_shop_dxf.py``; the output is deterministic.
"""

from __future__ import annotations

from pathlib import Path

import ezdxf


def main() -> Path:
    document = ezdxf.new("R2010")
    document.header["$INSUNITS"] = 4  # millimetres
    space = document.modelspace()
    space.add_lwpolyline([(0, 0), (16000, 0), (16000, 10000), (0, 10000)], close=True,
                         dxfattribs={"layer": "walls"})
    space.add_line((10000, 10000), (10000, 6500), dxfattribs={"layer": "walls"})
    for x in (2500, 5500, 8500):
        space.add_lwpolyline([(x, 2000), (x + 800, 2000), (x + 800, 7000), (x, 7000)],
                             close=True, dxfattribs={"layer": "shelves"})
    for x, y in ((12000, 3000), (14000, 3000)):
        space.add_circle((x, y), 250, dxfattribs={"layer": "columns"})
    space.add_text("checkout", dxfattribs={"layer": "notes", "insert": (12500, 8000)})
    path = Path(__file__).with_name("shop_floor.dxf")
    document.saveas(path)
    return path


if __name__ == "__main__":
    print(main())
