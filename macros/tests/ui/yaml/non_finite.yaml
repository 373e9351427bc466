name: bad
joints:
  - { sigma: 0, alpha: 0, d: .inf, theta: 0, r: 0 }
