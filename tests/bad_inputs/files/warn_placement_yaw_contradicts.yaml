study: tiny
cameras:
- candidate: 0
  yaw_deg: 200
