# office_mesh — an L-shaped office whose furniture is a real triangle mesh
# (office_furniture.obj, made by make_office_mesh.py: rows of desks, a meeting table, tall
# cabinets and a printer island).
#
# Elevated cameras: a ceiling grid at 2.9 m and wall positions at 2.6 m, every pose with
# several yaws and downward pitch samples, and two camera types at every pose (a wide and a
# cheaper-per-metre tele lens) for a mixed network. Targets are faces at 1.6 m that must reach
# the DORI "observe" density (62.5 px/m). People cannot stand inside furniture: the mesh is
# tested along the vertical from the floor to the face height.
name: office_mesh
description: L-shaped office with mesh furniture, ceiling and wall cameras with pitch samples
environment:
  boundary: [[0, 0], [12, 0], [12, 5], [6, 5], [6, 10], [0, 10]]
  wall_height: 3.0
  meshes:
    - file: office_furniture.obj
      scale: 1.0
camera_types:
  - name: wide
    resolution: [1920, 1080]
    hfov_deg: 100
    depth_of_field: [0.5, 15]
    cost: 1.0
  - name: tele
    resolution: [1920, 1080]
    hfov_deg: 50
    depth_of_field: [1.0, 25]
    cost: 1.4
mounts:
  - kind: ceiling
    height: 2.9
    spacing: 2.0
    yaw: 4
    pitch_deg: [-35, -60]
  - kind: wall
    height: 2.6
    spacing: 2.0
    offset: 0.05
    yaw: 3
    yaw_span_deg: 120
    pitch_deg: [-15, -30]
targets:
  height: 1.6
  sampling: {method: grid, spacing: 0.75}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  dori: observe
requirement:
  k: 1
  coverage: 0.9
