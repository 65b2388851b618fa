study: tiny
cameras:
- candidate: 0
  type: tele
