# Staubli RX-90, modified DH (Khalil-Kleinfinger).
# Source: W. Khalil and E. Dombre, Modeling, Identification and Control of
# Robots, Hermes Penton 2002, example 3.2 / table 3.2 (Staubli RX-90:
# D3 = 0.45 m, RL4 = 0.45 m), with the shoulder height 0.42 m in the base.
# Joint limits: Staubli RX 90 B characteristics sheet.
name: rx90
units: { length: m, angle: deg }
base: { z: 0.42 }
joints:
  - { sigma: 0, alpha: 0,   d: 0,    theta: 0, r: 0,    limits: [-160, 160] }
  - { sigma: 0, alpha: 90,  d: 0,    theta: 0, r: 0,    limits: [-200, 35] }
  - { sigma: 0, alpha: 0,   d: 0.45, theta: 0, r: 0,    limits: [-52, 232] }
  - { sigma: 0, alpha: -90, d: 0,    theta: 0, r: 0.45, limits: [-270, 270] }
  - { sigma: 0, alpha: 90,  d: 0,    theta: 0, r: 0,    limits: [-105, 120] }
  - { sigma: 0, alpha: -90, d: 0,    theta: 0, r: 0,    limits: [-270, 270] }
tool: { z: 0.10 }
