# A shared PTZ camera and seven users' requests (panorama coordinates in degrees).
# Run: camplan frames environments/frames/requests.yaml --plot frames.png
camera:
  pan: [-60, 60]        # reachable frame-centre range
  tilt: [-15, 15]
  zoom: [3, 12]         # frame width 4z, height 3z
requests:
  - {id: ann, x: -20, y: 4, z: 4}
  - {id: bob, x: -18, y: 5, z: 5}
  - {id: cy, x: -22, y: 2, z: 3.5}
  - {id: dee, x: 35, y: -6, z: 4}
  - {id: eve, x: 5, y: 10, z: 8}
  - {id: fay, x0: -30, y0: -10, x1: -10, y1: 8, z: 6}    # a rectangle with a desired size
  - {id: gus, x: 40, y: -4, z: 3, u: 2}                  # utility 2 (used by --metric crr)
