# ABB IRB 120, modified DH (converted from the standard DH form).
# Source: ABB IRB 120 product specification (3HAC035960-001), dimensions
# 290 / 270 / 70 / 302 / 72 mm and working ranges of axes 1-6.
name: irb120
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0,   d: 0,    theta: 0,   r: 0.29,  limits: [-165, 165] }
  - { sigma: 0, alpha: -90, d: 0,    theta: -90, r: 0,     limits: [-110, 110] }
  - { sigma: 0, alpha: 0,   d: 0.27, theta: 0,   r: 0,     limits: [-110, 70] }
  - { sigma: 0, alpha: -90, d: 0.07, theta: 0,   r: 0.302, limits: [-160, 160] }
  - { sigma: 0, alpha: 90,  d: 0,    theta: 0,   r: 0,     limits: [-120, 120] }
  - { sigma: 0, alpha: -90, d: 0,    theta: 0,   r: 0,     limits: [-400, 400] }
tool: { z: 0.072 }
