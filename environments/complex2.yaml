# complex2 — the second, larger cluttered floor of §4.3.2 (Fig. 4.2 right, Table 4.1
# "Environment 2").
#
# An irregular 20 m × 14 m floor (a notch cut out of one corner) with nine obstacles and two
# secured areas sampled four times denser. Eight cameras, k = 2, as in Table 4.1; the
# dissertation's IP needed 28 hours here.
name: complex2
description: irregular 20 m × 14 m floor, nine obstacles, two secured areas sampled 4× denser
environment:
  boundary: [[0, 0], [14, 0], [14, 4], [20, 4], [20, 14], [0, 14]]
  wall_height: 3.5
  obstacles:
    - {name: column 1, polygon: [[3, 3], [4, 3], [4, 4], [3, 4]], height: 3.5}
    - {name: column 2, polygon: [[9, 3], [10, 3], [10, 4], [9, 4]], height: 3.5}
    - {name: column 3, polygon: [[3, 9], [4, 9], [4, 10], [3, 10]], height: 3.5}
    - {name: column 4, polygon: [[9, 9], [10, 9], [10, 10], [9, 10]], height: 3.5}
    - {name: column 5, polygon: [[15, 9], [16, 9], [16, 10], [15, 10]], height: 3.5}
    - {name: wall stub, polygon: [[6, 6], [12, 6], [12, 6.3], [6, 6.3]], height: 3.5}
    - {name: racks, polygon: [[15, 6], [18, 6], [18, 7], [15, 7]], height: 2.0}
    - {name: counter, polygon: [[1, 11.5], [6, 11.5], [6, 12.3], [1, 12.3]], height: 1.1}
    - {name: booth, polygon: [[12, 11], [14, 11], [14, 14], [12, 14]], height: 2.4}
camera_types:
  - name: standard
    resolution: [1650, 1238]
    focal_length_mm: 8
    pixel_pitch_um: 5.6
mounts:
  - kind: wall
    height: 1.5
    spacing: 2.0
    offset: 0.05
    yaw: 5
    yaw_span_deg: 160
targets:
  height: 1.5
  sampling: {method: grid, spacing: 1.0}
  regions:
    - name: vault
      polygon: [[16, 10.5], [20, 10.5], [20, 14], [16, 14]]
      density: 4
    - name: entrance
      polygon: [[0, 0], [3, 0], [3, 2.5], [0, 2.5]]
      density: 4
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  min_pixels: 5
requirement:
  k: 2
  cameras: 8
