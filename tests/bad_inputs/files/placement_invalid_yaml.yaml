cameras: [
