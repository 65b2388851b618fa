study: office_mesh
solver: bip
status: optimal
objective: 5.0
bound: 4.999999999999996
eta: 0.9036
cameras:
- candidate: 406
  type: wide
  position: [11.0, 0.05, 2.6]
  yaw_deg: 130.0
  pitch_deg: -30.0
  location: 36
- candidate: 434
  type: wide
  position: [11.0, 4.95, 2.6]
  yaw_deg: 230.0
  pitch_deg: -30.0
  location: 39
- candidate: 490
  type: wide
  position: [5.95, 8.75, 2.6]
  yaw_deg: 220.0
  pitch_deg: -30.0
  location: 27
- candidate: 526
  type: wide
  position: [1.0, 9.95, 2.6]
  yaw_deg: 310.0
  pitch_deg: -30.0
  location: 11
- candidate: 586
  type: wide
  position: [0.05, 1.0, 2.6]
  yaw_deg: 40.0
  pitch_deg: -30.0
  location: 0
