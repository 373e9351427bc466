# A SCARA arm (RRRP), modified DH.
# Source: structure of the SCARA example of W. Khalil and E. Dombre,
# Modeling, Identification and Control of Robots (2002), chapter 3; arm
# lengths 325 + 275 mm and 200 mm stroke of an Epson LS6-602S.
name: scara
units: { length: mm, angle: deg }
base: { z: 400 }
joints:
  - { sigma: 0, alpha: 0, d: 0,   theta: 0, r: 0, limits: [-132, 132] }
  - { sigma: 0, alpha: 0, d: 325, theta: 0, r: 0, limits: [-150, 150] }
  - { sigma: 0, alpha: 0, d: 275, theta: 0, r: 0, limits: [-360, 360] }
  - { sigma: 1, alpha: 0, d: 0,   theta: 0, r: 0, limits: [-200, 0] }
tool: { z: -50 }
