cameras:
  - {candidate: 0, candidate: 1}
