name: bad
joints:
  - { sigma: 3, alpha: 0, d: 0, theta: 0, r: 0 }
