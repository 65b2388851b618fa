study: tiny
cameras:
- type: standard
  position:
  - 3.0
  - 1.0
  - 2.0
  yaw_deg: .inf
  pitch_deg: 0
