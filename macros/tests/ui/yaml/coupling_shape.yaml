name: bad
joints:
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }
coupling: [[1, 0], [0, 1, 0]]
