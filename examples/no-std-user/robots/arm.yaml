# A three-axis arm of the user's own.
name: arm
units: { length: mm, angle: deg }
base: { r: 250 }
joints:
  - { sigma: 0, alpha: 0,  d: 0,   theta: 0, r: 0, limits: [-170, 170] }
  - { sigma: 0, alpha: 90, d: 50,  theta: 0, r: 0, limits: [-90, 90] }
  - { sigma: 0, alpha: 0,  d: 300, theta: 0, r: 0, limits: [-150, 150] }
tool: { d: 250 }
