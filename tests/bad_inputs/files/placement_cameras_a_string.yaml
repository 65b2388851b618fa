cameras: all
