# Unimation PUMA 560, modified DH.
# Source: J. J. Craig, Introduction to Robotics: Mechanics and Control, 3rd ed.,
# Pearson 2005, section 3.7 (PUMA 560 link parameters, a2 = 431.8 mm,
# a3 = 20.3 mm, d3 = 150.05 mm, d4 = 431.8 mm). Joint limits: Unimate
# PUMA 500/600 equipment manual (as tabulated by Corke, Robotics Toolbox).
name: puma560
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0,   d: 0,      theta: 0, r: 0,       limits: [-160, 160] }
  - { sigma: 0, alpha: -90, d: 0,      theta: 0, r: 0,       limits: [-225, 45] }
  - { sigma: 0, alpha: 0,   d: 0.4318, theta: 0, r: 0.15005, limits: [-45, 225] }
  - { sigma: 0, alpha: -90, d: 0.0203, theta: 0, r: 0.4318,  limits: [-110, 170] }
  - { sigma: 0, alpha: 90,  d: 0,      theta: 0, r: 0,       limits: [-100, 100] }
  - { sigma: 0, alpha: -90, d: 0,      theta: 0, r: 0,       limits: [-266, 266] }
