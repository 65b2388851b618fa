study: tiny
cameras:
- candidate: '3'
