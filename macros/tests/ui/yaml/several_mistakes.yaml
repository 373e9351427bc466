name: several
joints:
  - { sigma: 2, alpha: 0, d: 0, theta: 0, r: 0, gear: 2 }
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }
coupling: [[1, 0]]
fixed: [j7.d]
