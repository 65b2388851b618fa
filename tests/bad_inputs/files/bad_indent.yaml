environment:
  boundary: 1
 wall_height: 3
