study: tiny
cameras:
- candidate: 0
  position:
  - 9
  - 9
  - 9
