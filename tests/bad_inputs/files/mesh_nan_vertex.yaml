name: tiny
environment:
  boundary:
  - - 0
    - 0
  - - 6
    - 0
  - - 6
    - 4
  - - 0
    - 4
  wall_height: 3.0
  obstacles:
  - name: pillar
    polygon:
    - - 2.8
      - 1.8
    - - 3.2
      - 1.8
    - - 3.2
      - 2.2
    - - 2.8
      - 2.2
    height: 3.0
  meshes:
  - file: nan_vertex.obj
camera_types:
- name: standard
  resolution:
  - 1280
  - 960
  hfov_deg: 90
mounts:
- kind: wall
  'on': boundary
  height: 2.5
  spacing: 2.0
  yaw: 4
  yaw_span_deg: 150
targets:
  height: 1.5
  sampling:
    method: grid
    spacing: 2.0
  orientations: 4
  size: 0.2
requirement:
  k: 1
  cameras: 2
