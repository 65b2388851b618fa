# shop_dxf — a shop floor read from a CAD drawing (shop_floor.dxf, made by make_shop_dxf.py).
#
# The DXF is in millimetres. Layer "walls": the outer outline (the boundary, 3 m walls) and a
# partition drawn as a line (a 10 cm thin wall); layer "shelves": three 1.8 m shelving units;
# layer "columns": two round columns. Ceiling cameras look down at faces at 1.6 m.
name: shop_dxf
description: 16 m × 10 m shop floor from a DXF plan, shelves and columns, ceiling cameras
environment:
  dxf: shop_floor.dxf
  units: mm
  layers:
    walls: {height: 3.0}
    shelves: {height: 1.8}
    columns: {height: 3.0, role: obstacles}
camera_types:
  - name: dome
    resolution: [1920, 1080]
    hfov_deg: 90
    depth_of_field: [0.5, 18]
mounts:
  - kind: ceiling
    height: 2.9
    spacing: 2.0
    yaw: 4
    pitch_deg: [-40]
targets:
  height: 1.6
  sampling: {method: grid, spacing: 1.0}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  dori: observe
requirement:
  k: 1
  coverage: 0.9
