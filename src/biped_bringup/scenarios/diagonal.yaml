name: diagonal
description: Walk diagonally, 0.3 m/s forward and 0.2 m/s to the left, ramped between 0.5 s and 1.5 s, held to 5 s.
duration: 5.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 1.5, vx: 0.3, vy: 0.2}
seed: 0
