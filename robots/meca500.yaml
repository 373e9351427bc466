# Mecademic Meca500 (R3), modified DH.
# Source: Meca500 R3 user manual (Mecademic), section "Dimensions and
# joint limits": 135 / 135 / 38 / 120 / 70 mm; joint ranges +-175, -70..90,
# -135..70, +-170, +-115, +-180 degrees.
name: meca500
units: { length: mm, angle: deg }
joints:
  - { sigma: 0, alpha: 0,   d: 0,   theta: 0,   r: 135, limits: [-175, 175] }
  - { sigma: 0, alpha: -90, d: 0,   theta: -90, r: 0,   limits: [-70, 90] }
  - { sigma: 0, alpha: 0,   d: 135, theta: 0,   r: 0,   limits: [-135, 70] }
  - { sigma: 0, alpha: -90, d: 38,  theta: 0,   r: 120, limits: [-170, 170] }
  - { sigma: 0, alpha: 90,  d: 0,   theta: 0,   r: 0,   limits: [-115, 115] }
  - { sigma: 0, alpha: -90, d: 0,   theta: 0,   r: 0,   limits: [-180, 180] }
tool: { z: 70 }
