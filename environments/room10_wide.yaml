# room10_wide — room10 with a 120° horizontal field of view: one fit of the dissertation's
# camera to its numbers (§3.5.1), not a reading the text proves.
#
# The text gives "a pixel width of 5.6 µm, focal length of 8 cm and the field of view of 60
# degrees", which do not fit together (60° across at 8 cm would need 16,500 pixels). Read
# literally as a 60° horizontal field of view (room10.yaml), eleven cameras see at most 95–96 %
# of the Fig. 3.6c target samples twice and η stays near 0.73, where the dissertation reports
# 0.99 and η = 0.92. Read as a 60° half-angle — 120° across — Algorithm 1 stops at exactly the
# dissertation's 4 → 8 → 11 cameras (results/fig_3_6.md; of 60°, 90°, 110° and 120° only 120°
# does) and
# Fig. 3.9's counts for η = 0.8 come out as published, 6 / 8 / 12 with k = 2
# (results/fig_3_9.md; the literal 60° needs 12 / 15 / 20). Table 3.2 alone does not single
# out 120°: 90° fits its covered fractions about as well and 110° fits its η better
# (results/fov_reading.md). Everything else is room10.
name: room10_wide
description: room10 with 120° cameras (a fit of the dissertation's camera; see the comment)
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
