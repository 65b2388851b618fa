study: tiny
cameras:
- type:
  - standard
  position:
  - 3.0
  - 1.0
  - 2.0
  yaw_deg: 90
  pitch_deg: 0
