study: tiny
cameras:
- type: standard
  position:
  - 3
  - 1
  - 5
  yaw_deg: 90
  pitch_deg: 0
