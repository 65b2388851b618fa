study: tiny
cameras:
- candidate: true
