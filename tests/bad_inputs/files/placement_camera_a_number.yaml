study: tiny
cameras:
- 5
