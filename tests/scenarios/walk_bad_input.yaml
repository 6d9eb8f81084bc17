# tests/test_bad_input_system.py: walk at 0.3 m/s while a separate process injects bad messages on every
# topic a node subscribes to (sim t in [0.8, 3.0] s); the last second lets every node report its counters.
name: walk_bad_input
description: walk 0.3 m/s for 4.5 s under injected bad messages (issue 13)
duration: 4.5
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.3}
  - {t: 0.8, vx: 0.3}
