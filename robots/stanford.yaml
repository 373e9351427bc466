# Stanford arm (RRPRRR), modified DH.
# Source: R. P. Paul, Robot Manipulators: Mathematics, Programming and
# Control, MIT Press 1981 (d1 = 0.412, d2 = 0.154, d6 = 0.263 m), in the
# modified form of W. Khalil and E. Dombre (2002), example 3.1.
name: stanford
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0,   d: 0, theta: 0, r: 0.412, limits: [-170, 170] }
  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0.154, limits: [-170, 170] }
  - { sigma: 1, alpha: 90,  d: 0, theta: 0, r: 0,     limits: [0.3, 1.2] }
  - { sigma: 0, alpha: 0,   d: 0, theta: 0, r: 0,     limits: [-170, 170] }
  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0,     limits: [-90, 90] }
  - { sigma: 0, alpha: 90,  d: 0, theta: 0, r: 0,     limits: [-170, 170] }
tool: { z: 0.263 }
