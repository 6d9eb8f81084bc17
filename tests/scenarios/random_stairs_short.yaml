# tests/test_sweep.py: 1 s of walking onto random stairs (seeded: `biped sweep --seeds` replaces both seeds),
# short enough for a sweep on two workers and the same runs made serially in about a minute.
name: random_stairs_short
description: walk ramped to 1.0 m/s over 0.2-0.8 s onto random stairs from x = 0.15 m, 1 s
duration: 1.0   # s
gait: walk
model: 3
terrain:
  random_stairs: {seed: 0, start_x: 0.15}   # m
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 0.2, vx: 0.0}
  - {t: 0.8, vx: 1.0}
seed: 0
