study: room10
solver: bip
status: time_limit
objective: 528.0
bound: 603.0
eta: 0.6592
cameras:
- candidate: 70
  type: fire-i
  position: [8.5, 0.05, 1.5]
  yaw_deg: 146.25
  pitch_deg: 0.0
  location: 26
- candidate: 79
  type: fire-i
  position: [9.5, 0.05, 1.5]
  yaw_deg: 168.75
  pitch_deg: 0.0
  location: 28
- candidate: 161
  type: fire-i
  position: [9.5, 9.95, 1.5]
  yaw_deg: 213.75
  pitch_deg: 0.0
  location: 29
- candidate: 169
  type: fire-i
  position: [8.5, 9.95, 1.5]
  yaw_deg: 213.75
  pitch_deg: 0.0
  location: 27
- candidate: 283
  type: fire-i
  position: [0.05, 4.5, 1.5]
  yaw_deg: 348.75
  pitch_deg: 0.0
  location: 4
- candidate: 291
  type: fire-i
  position: [0.05, 3.5, 1.5]
  yaw_deg: 348.75
  pitch_deg: 0.0
  location: 3
- candidate: 310
  type: fire-i
  position: [0.05, 1.5, 1.5]
  yaw_deg: 56.25
  pitch_deg: 0.0
  location: 1
- candidate: 318
  type: fire-i
  position: [0.05, 0.5, 1.5]
  yaw_deg: 56.25
  pitch_deg: 0.0
  location: 0
