name: walk_2p0
description: Fast walk, ramp to 2.0 m/s between 0.5 s and 3.0 s, held to 6 s.
duration: 6.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 3.0, vx: 2.0}
seed: 0
