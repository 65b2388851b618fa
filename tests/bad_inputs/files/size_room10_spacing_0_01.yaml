# room10 — the dissertation's simulation room (§3.5.1, Fig. 3.6–3.7, Table 3.2).
#
# A 10 m × 10 m room with a single obstacle. Cameras hang along the walls at the target
# height (1.5 m), every metre, 8 yaw samples spread over the half-plane facing into the room.
# The camera follows the text: 5.6 µm pixels, 8 mm focal length and a 60° horizontal field of
# view (so 1650 px across); the target is a 20 cm square, seen from the front half (Θ = 180°),
# and must project to more than T = 5 px. Each sample must be seen by k = 2 cameras; the
# dissertation places 8–11 of them (Table 3.2). This is camplan's default study (`make run`).
name: room10
description: 10 m × 10 m room with one obstacle, cameras along the walls at target height
environment:
  boundary: [[0, 0], [10, 0], [10, 10], [0, 10]]
  wall_height: 3.0
  obstacles:
    - name: pillar
      polygon: [[6, 3], [7.5, 3], [7.5, 5], [6, 5]]
      height: 3.0
camera_types:
  - name: fire-i
    resolution: [1650, 1238]
    focal_length_mm: 8
    pixel_pitch_um: 5.6
    cost: 1
mounts:
  - kind: wall
    height: 1.5
    spacing: 1.0
    offset: 0.05
    yaw: 8
    yaw_span_deg: 180
targets:
  height: 1.5
  sampling: {method: grid, spacing: 0.01}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  min_pixels: 5
requirement:
  k: 2
  cameras: 8
