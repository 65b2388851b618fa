# room10_wide — room10 with a 120° horizontal field of view: the reading of the dissertation's
# camera under which its Table 3.2 reproduces (§3.5.1).
#
# The text gives "a pixel width of 5.6 µm, focal length of 8 cm and the field of view of 60
# degrees", which do not fit together (60° across at 8 cm would need 16,500 pixels). Read
# literally as a 60° horizontal field of view (room10.yaml), eleven cameras see at most 96 % of
# the Fig. 3.6c target samples twice and η stays near 0.73, where the dissertation reports
# 0.99 and η = 0.92. Read as a 60° half-angle — 120° across — the covered fractions (1.00 /
# 1.00 / 0.99 / 0.98 for 11 / 10 / 9 / 8 cameras), greedy's and η (0.92–0.94) come within a
# few points of Table 3.2 (benchmarks/table_3_2.py), and Fig. 3.9's camera counts for η = 0.8
# under occlusion come out exactly as published, 6 / 8 / 12 with k = 2 (benchmarks/fig_3_9.py;
# the literal 60° needs 12 / 15 / 20). Everything else is room10.
name: room10_wide
description: room10 with 120° cameras (the field of view under which Table 3.2 reproduces)
environment:
  boundary: [[0, 0], [10, 0], [10, 10], [0, 10]]
  wall_height: 3.0
  obstacles:
    - name: pillar
      polygon: [[6, 3], [7.5, 3], [7.5, 5], [6, 5]]
      height: 3.0
camera_types:
  - name: wide
    resolution: [1650, 1238]
    hfov_deg: 120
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
  sampling: {method: grid, spacing: 1.0}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  min_pixels: 5
requirement:
  k: 2
  cameras: 8
