study: tiny
cameras:
- candidate: 0
  yaw: 3
