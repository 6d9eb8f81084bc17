# tests/test_controller_system.py: stand 3 s, then walk 3 s at 0.3 m/s.
# scenario.py has no gait schedule: the run starts in gait stand (double support) and the test publishes
# std_msgs/String "walk" on the mpc_node's /gait_cmd at sim t >= 2.7 s; the scheduler applies a gait change at
# the next cycle boundary (0.3 s cycles), i.e. at t = 3.0 s. The command ramps 0 -> 0.3 m/s over 3.0-3.5 s.
name: stand3_walk3
description: stand 3 s (double support), walk from t = 3 s (gait change on /gait_cmd), 0.3 m/s from 3.5 s
duration: 6.0
gait: stand
model: 3
commands:
  - {t: 0.0}
  - {t: 3.0, vx: 0.0}
  - {t: 3.5, vx: 0.3}
