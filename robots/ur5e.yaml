# Universal Robots UR5e, modified DH (converted from UR's standard DH table).
# Source: Universal Robots, "DH parameters for calculations of kinematics and
# dynamics" (UR5e: d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333,
# d5 = 0.0997, d6 = 0.0996 m). Joints 2, 3 and 4 are parallel: Hayati's beta
# is added on frames 3 and 4 automatically.
name: ur5e
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0,  d: 0,       theta: 0, r: 0.1625, limits: [-360, 360] }
  - { sigma: 0, alpha: 90, d: 0,       theta: 0, r: 0,      limits: [-360, 360] }
  - { sigma: 0, alpha: 0,  d: -0.425,  theta: 0, r: 0,      limits: [-180, 180] }
  - { sigma: 0, alpha: 0,  d: -0.3922, theta: 0, r: 0.1333, limits: [-360, 360] }
  - { sigma: 0, alpha: 90, d: 0,       theta: 0, r: 0.0997, limits: [-360, 360] }
  - { sigma: 0, alpha: -90, d: 0,      theta: 0, r: 0.0996, limits: [-360, 360] }
