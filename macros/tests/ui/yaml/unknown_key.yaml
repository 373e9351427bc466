name: bad
joints:
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, lenght: 1 }
