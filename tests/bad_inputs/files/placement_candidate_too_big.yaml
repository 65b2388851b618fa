study: tiny
cameras:
- candidate: 1000000000
