name: mixed
units: { length: m, angle: deg }
base: { z: 0.4 }
tool: { r: 0.1, yaw: 90 }
joints:
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }
