study: tiny
cameras:
- type: standard
  position:
  - true
  - 1
  - 2
  yaw_deg: 90
  pitch_deg: 0
