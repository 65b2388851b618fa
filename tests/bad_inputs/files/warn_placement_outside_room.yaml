study: tiny
cameras:
- type: standard
  position:
  - 20
  - 20
  - 2
  yaw_deg: 90
  pitch_deg: 0
