study: tiny
cameras: []
