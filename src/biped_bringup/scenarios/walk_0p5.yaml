name: walk_0p5
description: Walk forward, ramp to 0.5 m/s between 0.5 s and 1.5 s, held to 10 s.
duration: 10.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 0.5, vx: 0.0}
  - {t: 1.5, vx: 0.5}
seed: 0
