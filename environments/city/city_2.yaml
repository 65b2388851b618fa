# The study (a dictionary in the study-file schema) of a ``blocks`` × ``blocks`` district. Regenerate with
# python environments/make_city.py 2 --seed 0
name: city_2
description: "synthetic district of 2\xD72 blocks (seed 0), written by environments/make_city.py"
environment:
  boundary:
  - [0, 0]
  - [116.0, 0]
  - [116.0, 116.0]
  - [0, 116.0]
  wall_height: 35.0
  obstacles:
  - name: b0-0-0
    polygon:
    - [13.53, 15.13]
    - [25.91, 15.13]
    - [25.91, 49.29]
    - [13.53, 49.29]
    height: 24.0
  - name: b0-0-1
    polygon:
    - [31.82, 15.37]
    - [48.87, 15.37]
    - [48.87, 24.99]
    - [31.82, 24.99]
    height: 26.9
  - name: b0-0-2
    polygon:
    - [30.8, 29.45]
    - [50.15, 29.45]
    - [50.15, 48.77]
    - [30.8, 48.77]
    height: 19.9
  - name: b0-1-0
    polygon:
    - [13.56, 65.75]
    - [28.23, 65.75]
    - [28.23, 101.21]
    - [13.56, 101.21]
    height: 21.5
  - name: b0-1-1
    polygon:
    - [33.34, 67.49]
    - [48.54, 67.49]
    - [48.54, 101.13]
    - [33.34, 101.13]
    height: 22.3
  - name: b1-0-0
    polygon:
    - [66.28, 13.77]
    - [83.32, 13.77]
    - [83.32, 49.45]
    - [66.28, 49.45]
    height: 14.8
  - name: b1-0-1
    polygon:
    - [88.73, 15.28]
    - [100.63, 15.28]
    - [100.63, 49.78]
    - [88.73, 49.78]
    height: 20.6
  - name: b1-1-0
    polygon:
    - [66.18, 66.28]
    - [81.85, 66.28]
    - [81.85, 102.05]
    - [66.18, 102.05]
    height: 21.7
  - name: b1-1-1
    polygon:
    - [86.8, 67.17]
    - [100.93, 67.17]
    - [100.93, 102.02]
    - [86.8, 102.02]
    height: 27.3
camera_types:
- name: street-1080p
  resolution: [1920, 1080]
  hfov_deg: 70
  depth_of_field: [1.0, 60.0]
  cost: 1
mounts:
- kind: wall
  name: facades
  'on': obstacles
  height: 5.0
  spacing: 6.0
  offset: 0.1
  yaw: 3
  yaw_span_deg: 120
  pitch_deg: [-15.0]
- kind: points
  name: poles
  points:
  - [6.0, 6.0, 6.0]
  - [6.0, 58.0, 6.0]
  - [6.0, 110.0, 6.0]
  - [6.0, 32.0, 6.0]
  - [6.0, 84.0, 6.0]
  - [58.0, 6.0, 6.0]
  - [58.0, 58.0, 6.0]
  - [58.0, 110.0, 6.0]
  - [58.0, 32.0, 6.0]
  - [58.0, 84.0, 6.0]
  - [110.0, 6.0, 6.0]
  - [110.0, 58.0, 6.0]
  - [110.0, 110.0, 6.0]
  - [110.0, 32.0, 6.0]
  - [110.0, 84.0, 6.0]
  - [32.0, 6.0, 6.0]
  - [32.0, 58.0, 6.0]
  - [32.0, 110.0, 6.0]
  - [84.0, 6.0, 6.0]
  - [84.0, 58.0, 6.0]
  - [84.0, 110.0, 6.0]
  yaw: 8
  yaw_span_deg: 360
  pitch_deg: [-20.0]
targets:
  height: 1.5
  sampling: {method: grid, spacing: 2.0}
  orientations: 8
  size: 0.2
  angle_of_view_deg: 180
  min_pixels: 10
requirement: {k: 1, cameras: 40}
