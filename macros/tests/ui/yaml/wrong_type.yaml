name: bad
joints:
  - { sigma: 0, alpha: ninety, d: 0, theta: 0, r: 0 }
