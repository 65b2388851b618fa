# complex1 — the first cluttered floor of §4.3.2 (Fig. 4.2 left, Table 4.1 "Environment 1").
#
# A 12 m × 9 m floor with five obstacles of different heights (a low counter does not block
# a line of sight above it) and a secured area (blue in Fig. 4.2) sampled four times denser
# than the rest. Eight cameras, k = 2, exactly as in Table 4.1.
name: complex1
description: cluttered 12 m × 9 m floor, five obstacles, secured area sampled 4× denser
environment:
  boundary: [[0, 0], [12, 0], [12, 9], [0, 9]]
  wall_height: 3.0
  obstacles:
    - {name: column A, polygon: [[2.5, 2.5], [3.5, 2.5], [3.5, 3.5], [2.5, 3.5]], height: 3.0}
    - {name: column B, polygon: [[8.5, 2.5], [9.5, 2.5], [9.5, 3.5], [8.5, 3.5]], height: 3.0}
    - {name: partition, polygon: [[5.0, 5.5], [7.5, 5.5], [7.5, 5.8], [5.0, 5.8]], height: 2.2}
    - {name: counter, polygon: [[4.5, 1.0], [7.0, 1.0], [7.0, 1.8], [4.5, 1.8]], height: 1.0}
    - {name: cabinet, polygon: [[10.5, 6.5], [12.0, 6.5], [12.0, 9.0], [10.5, 9.0]], height: 2.0}
camera_types:
  - name: standard
    resolution: [1650, 1238]
    focal_length_mm: 8
    pixel_pitch_um: 5.6
mounts:
  - kind: wall
    height: 1.5
    spacing: 1.5
    offset: 0.05
    yaw: 5
    yaw_span_deg: 160
targets:
  height: 1.5
  sampling: {method: grid, spacing: 1.5}
  regions:
    - name: secured area
      polygon: [[0.0, 6.0], [4.5, 6.0], [4.5, 9.0], [0.0, 9.0]]
      density: 4
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  min_pixels: 5
requirement:
  k: 2
  cameras: 8
