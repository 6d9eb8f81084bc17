name: sideways_0p2
description: Walk sideways (+y) at 0.2 m/s, ramped between 0.5 s and 1.5 s, held to 5 s.
duration: 5.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0, vy: 0.0}
  - {t: 0.5, vy: 0.0}
  - {t: 1.5, vy: 0.2}
seed: 0
