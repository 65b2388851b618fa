# camplan's bundled camera catalogue: generic camera types, not products.
#
# Each entry is what a datasheet gives: the sensor (its optical-format name, its pixel pitch
# in micrometres and its resolution), the lens (a fixed focal length, or a varifocal range in
# millimetres) and a cost placeholder in cost units (set your own prices in the study:
# `cost:` beside `catalogue:` overrides it). The sensors are typical of current IP cameras
# (the 2 MP 1/2.8" sensor with 2.9 µm pixels, the 4 MP 1/3" and the 8 MP 1/1.8" sensors with
# 2.0 µm pixels); the sensor width is resolution × pitch. The pinhole model does not cover
# fisheye lenses, so there are none here.
#
# A study selects one by name and may pick a focal length inside a varifocal range
# (default: the widest end):
#   camera_types:
#     - {name: lobby, catalogue: generic-4mp-vari-2.8-12, focal_length_mm: 6}
generic-2mp-fixed-2.8:
  description: 2 MP bullet/dome, fixed 2.8 mm lens (≈ 90° wide)
  sensor: 1/2.8"
  resolution: [1920, 1080]
  pixel_pitch_um: 2.9
  focal_length_mm: 2.8
  cost: 1.0
generic-2mp-vari-2.8-12:
  description: 2 MP bullet/dome, motorised varifocal 2.8–12 mm
  sensor: 1/2.8"
  resolution: [1920, 1080]
  pixel_pitch_um: 2.9
  focal_range_mm: [2.8, 12]
  cost: 1.3
generic-2mp-fixed-8:
  description: 2 MP bullet, fixed 8 mm lens for corridors and entrances (≈ 38°)
  sensor: 1/2.8"
  resolution: [1920, 1080]
  pixel_pitch_um: 2.9
  focal_length_mm: 8
  cost: 1.1
generic-4mp-fixed-4:
  description: 4 MP dome, fixed 4 mm lens (≈ 65°)
  sensor: 1/3"
  resolution: [2560, 1440]
  pixel_pitch_um: 2.0
  focal_length_mm: 4
  cost: 1.2
generic-4mp-vari-2.8-12:
  description: 4 MP bullet/dome, motorised varifocal 2.8–12 mm
  sensor: 1/3"
  resolution: [2560, 1440]
  pixel_pitch_um: 2.0
  focal_range_mm: [2.8, 12]
  cost: 1.6
generic-8mp-vari-3.6-10:
  description: 8 MP (4K) bullet, motorised varifocal 3.6–10 mm
  sensor: 1/1.8"
  resolution: [3840, 2160]
  pixel_pitch_um: 2.0
  focal_range_mm: [3.6, 10]
  cost: 2.2
