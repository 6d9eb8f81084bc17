name: turn_1p0_walk_0p5
description: Walk at 0.5 m/s while turning at 1.0 rad/s (a circle of 0.5 m radius), ramped between 0.5 s and 2.0 s, held to 6 s.
duration: 6.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 2.0, vx: 0.5, wz: 1.0}
seed: 0
