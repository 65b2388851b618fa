# square — the simple topology of §4.3.1 (Fig. 4.1): a 7 m × 7 m empty square.
#
# 28 wall positions (7 per side, every metre) × 8 yaw orientations over the full circle, and
# 49 target positions (a 7 × 7 grid) × 8 orientations, as in the dissertation. Cameras at the
# target height; the dissertation places 2–8 cameras with k = 2 (Table/Fig. 4.1).
name: square
description: 7 m square, 28 wall positions × 8 yaws, 49 target positions × 8 orientations
environment:
  boundary: [[0, 0], [7, 0], [7, 7], [0, 7]]
  wall_height: 3.0
camera_types:
  - name: standard
    resolution: [1650, 1238]
    focal_length_mm: 8
    pixel_pitch_um: 5.6
mounts:
  - kind: wall
    height: 1.5
    spacing: 1.0
    offset: 0.05
    yaw: 8
    yaw_reference: absolute
targets:
  height: 1.5
  sampling: {method: grid, spacing: 1.0}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  min_pixels: 5
requirement:
  k: 2
  cameras: 8
