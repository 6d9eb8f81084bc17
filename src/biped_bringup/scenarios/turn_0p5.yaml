name: turn_0p5
description: Turn in place at 0.5 rad/s, ramped between 0.5 s and 1.5 s, held to 5 s.
duration: 5.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 1.5, wz: 0.5}
seed: 0
