# tests/test_loop_vs_graph.py: 1.5 s of walking whose command and posture change (a ramp to 0.4 m/s with a
# turn, and a 3 deg pitch step), so the run depends on the stamped commands reaching each MPC tick on time:
# the node graph must still equal the plain loop bit for bit.
name: walk_ramp_turn_1p5
description: walk, ramp to 0.4 m/s and 0.3 rad/s over 0.3-1.0 s, pitch 3 deg from 0.75 s (plain loop vs graph)
duration: 1.5
gait: walk
model: 3
commands:
  - {t: 0.0}
  - {t: 0.3}
  - {t: 1.0, vx: 0.4, wz: 0.3}
posture:
  - {t: 0.75, pitch_deg: 3.0}
