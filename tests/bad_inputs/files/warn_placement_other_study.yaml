study: room10
cameras:
- candidate: 0
