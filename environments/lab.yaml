# lab — the real-life laboratory of §3.5.2 (Fig. 3.11–3.13, Table 3.5).
#
# A 7.6 m × 3.7 m × 2.5 m room with two desks and a shelf along three of the four walls.
# Seven Unibrain Fire-i400 cameras (640 × 480, 8 mm lens set to 60° × 45°) hang at 1.5 m,
# roughly level with the targets, so mutual occlusion matters: the dissertation optimizes
# with β_m = 65° (guaranteeing any occluder up to β = 45°). Wall positions behind the shelf
# fall inside it and are dropped. Each sample must be seen by k = 2 cameras.
name: lab
description: 7.6 m × 3.7 m lab with two desks and a shelf, 7 cameras at 1.5 m
environment:
  boundary: [[0, 0], [7.6, 0], [7.6, 3.7], [0, 3.7]]
  wall_height: 2.5
  obstacles:
    - name: desk south
      polygon: [[1.0, 0.0], [3.4, 0.0], [3.4, 0.75], [1.0, 0.75]]
      height: 0.75
    - name: desk north
      polygon: [[3.6, 2.95], [6.4, 2.95], [6.4, 3.7], [3.6, 3.7]]
      height: 0.75
    - name: shelf west
      polygon: [[0.0, 0.6], [0.45, 0.6], [0.45, 3.1], [0.0, 3.1]]
      height: 1.8
camera_types:
  - name: fire-i400
    resolution: [640, 480]
    hfov_deg: 60
    vfov_deg: 45
mounts:
  - kind: wall
    height: 1.5
    spacing: 0.5
    offset: 0.05
    yaw: 7
    yaw_span_deg: 150
targets:
  height: 1.3
  sampling: {method: grid, spacing: 0.5}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  min_pixels: 5
  occlusion: {beta_deg: 45, beta_m_deg: 65}
requirement:
  k: 2
  cameras: 7
