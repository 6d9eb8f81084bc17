# tests/test_loop_vs_graph.py: 1.5 s of walking in place with a constant zero command (the /cmd_vel stream
# carries zeros, so the run does not depend on when a command arrives); gait walk exercises the estimator's
# contact timing from /gait_state, which standing would not.
name: walk_in_place_1p5
description: walk in place 1.5 s, constant zero command (plain loop vs node graph)
duration: 1.5
gait: walk
model: 3
commands:
  - {t: 0.0}
