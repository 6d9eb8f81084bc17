name: push_recovery
description: Walk at 0.5 m/s (ramped 0.5-1.5 s); a lateral push of 30 N for 0.1 s (3 N s) at t = 3 s; 6 s.
duration: 6.0   # s
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.5}
  - {t: 1.5, vx: 0.5}
pushes:
  - {t: 3.0, force: [0.0, 30.0, 0.0], duration: 0.1}   # N (world), s
seed: 0
