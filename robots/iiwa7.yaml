# KUKA LBR iiwa 7 R800, modified DH.
# Source: KUKA LBR iiwa 7 R800 specification (Spez LBR iiwa V7), link
# lengths 340 / 400 / 400 mm and flange 126 mm, axis ranges +-170, +-120,
# +-170, +-120, +-170, +-120, +-175 degrees; the alternating-axis MDH form
# as in e.g. Corke's Robotics Toolbox model LBR7.
name: iiwa7
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0,   d: 0, theta: 0, r: 0.34, limits: [-170, 170] }
  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0,    limits: [-120, 120] }
  - { sigma: 0, alpha: 90,  d: 0, theta: 0, r: 0.40, limits: [-170, 170] }
  - { sigma: 0, alpha: 90,  d: 0, theta: 0, r: 0,    limits: [-120, 120] }
  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0.40, limits: [-170, 170] }
  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0,    limits: [-120, 120] }
  - { sigma: 0, alpha: 90,  d: 0, theta: 0, r: 0,    limits: [-175, 175] }
tool: { z: 0.126 }
