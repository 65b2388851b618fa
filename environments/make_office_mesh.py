"""Write ``office_furniture.obj``: the furniture of the ``office_mesh`` study as one mesh.

Run from anywhere: ``python environments/make_office_mesh.py``. The file is committed; this
script documents how it was made and rebuilds it byte for byte (fixed geometry, no randomness).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

#: (centre x, centre y, size x, size y, height) in metres for every piece of furniture.
FURNITURE = [
    # two rows of desks in the long wing
    *[(1.6 + 2.2 * i, 1.4, 1.6, 0.8, 0.75) for i in range(5)],
    *[(1.6 + 2.2 * i, 3.4, 1.6, 0.8, 0.75) for i in range(4)],
    # meeting table and tall cabinets in the short wing
    (3.0, 7.5, 2.4, 1.2, 0.75),
    (0.3, 6.5, 0.6, 1.8, 1.9),
    (5.7, 8.8, 0.6, 1.8, 1.9),
    # a printer island
    (10.8, 4.3, 1.2, 0.6, 1.2),
]


def furniture_mesh() -> trimesh.Trimesh:
    boxes = []
    for cx, cy, sx, sy, height in FURNITURE:
        box = trimesh.creation.box(extents=[sx, sy, height])
        box.apply_translation([cx, cy, height / 2])
        boxes.append(box)
    return trimesh.util.concatenate(boxes)


def main() -> Path:
    path = Path(__file__).with_name("office_furniture.obj")
    mesh = furniture_mesh()
    mesh.vertices = np.round(mesh.vertices, 6)
    path.write_text(trimesh.exchange.obj.export_obj(mesh, include_normals=False))
    return path


if __name__ == "__main__":
    print(main())
