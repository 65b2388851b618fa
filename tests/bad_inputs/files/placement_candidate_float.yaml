study: tiny
cameras:
- candidate: 1.0
