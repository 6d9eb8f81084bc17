# tests/test_determinism_system.py: a short walk, run three times in lockstep; the runs must be identical.
name: walk_1p5s
description: walk 0.3 m/s for 1.5 s (determinism of the lockstep graph)
duration: 1.5
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.3, vx: 0.3}
