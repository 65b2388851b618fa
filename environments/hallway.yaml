# hallway — the shopping-mall hallway of §3.5.1 "Realistic occupant traffic" (Fig. 3.10).
#
# A T-shaped space: a 14 m corridor across the top (y 6–9 m) with an opening at each end,
# above a 6 m × 6 m hall. People mostly walk from one opening to the other; the
# random-walk traffic prior (declared under targets.traffic) weights the samples by where
# walkers spend their time. Four cameras, k = 1.
name: hallway
description: T-shaped hallway with two openings on the top side (traffic-prior study)
environment:
  boundary: [[4, 0], [10, 0], [10, 6], [14, 6], [14, 9], [0, 9], [0, 6], [4, 6]]
  wall_height: 3.0
  openings:
    - {name: west door, segment: [[0, 6.5], [0, 8.5]]}
    - {name: east door, segment: [[14, 6.5], [14, 8.5]]}
  obstacles:
    - name: kiosk
      polygon: [[6.2, 2.2], [7.8, 2.2], [7.8, 3.4], [6.2, 3.4]]
      height: 2.2
camera_types:
  - name: dome
    resolution: [1920, 1080]
    hfov_deg: 70
mounts:
  - kind: wall
    height: 2.6
    spacing: 1.0
    offset: 0.05
    yaw: 5
    yaw_span_deg: 150
    pitch_deg: [-15]
targets:
  height: 1.6
  sampling: {method: grid, spacing: 1.0}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  dori: observe
  # People walk from one opening to the other: the random-walk prior of §3.5.1 weights the
  # samples by its stationary distribution. Remove this line for the uniform prior.
  traffic: {model: random_walk, move: 0.5, toward: 0.99, destination: other}
requirement:
  k: 1
  cameras: 4
