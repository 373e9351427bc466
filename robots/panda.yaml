# Franka Emika Panda, modified DH.
# Source: Franka Control Interface documentation, "Robot and interface
# specifications", Denavit-Hartenberg parameters (Craig's convention) and
# joint limits; flange at d = 0.107 m.
name: panda
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0,   d: 0,       theta: 0, r: 0.333, limits: [-166, 166] }
  - { sigma: 0, alpha: -90, d: 0,       theta: 0, r: 0,     limits: [-101, 101] }
  - { sigma: 0, alpha: 90,  d: 0,       theta: 0, r: 0.316, limits: [-166, 166] }
  - { sigma: 0, alpha: 90,  d: 0.0825,  theta: 0, r: 0,     limits: [-176, -4] }
  - { sigma: 0, alpha: -90, d: -0.0825, theta: 0, r: 0.384, limits: [-166, 166] }
  - { sigma: 0, alpha: 90,  d: 0,       theta: 0, r: 0,     limits: [-1, 215] }
  - { sigma: 0, alpha: 90,  d: 0.088,   theta: 0, r: 0,     limits: [-166, 166] }
tool: { z: 0.107 }
