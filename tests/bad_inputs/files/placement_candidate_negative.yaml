study: tiny
cameras:
- candidate: -1
