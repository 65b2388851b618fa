study: tiny
cameras:
- type: standard
  position:
  - '1'
  - '1'
  - '2'
  yaw_deg: 90
  pitch_deg: 0
