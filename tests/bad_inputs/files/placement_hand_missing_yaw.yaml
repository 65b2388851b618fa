study: tiny
cameras:
- type: standard
  position:
  - 1
  - 1
  - 2
