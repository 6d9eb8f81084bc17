name: walk_in_place
description: Walking gait with a zero velocity command, 5 s.
duration: 5.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0, vx: 0.0}
seed: 0
