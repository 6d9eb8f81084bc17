# Parameters several nodes read, set once for all of them: every node is started with this file before its
# own (biped run, biped launch; by hand: --params-file shared.yaml --params-file <node>.yaml). The plain loop
# (biped loop, the sweeps, the benchmarks) reads the same files.
#   mpc_dt             s, MPC period (mpc_node plans on it, estimator_node and lowlevel_node wait on its ticks)
#   sync               lockstep | realtime (sim_node, estimator_node, lowlevel_node)
#   swing_apex_height, swing_apex_phase, swing_apex_hold, swing_apex_reference_duration,
#   swing_horizontal_blend, swing_land_early   the swing curve (mpc_node's timing, lowlevel_node's tracking)
# Only values that differ from the defaults belong here; every parameter with its default, unit and meaning
# is in docs/PARAMETERS.md (`biped params`). E.g.:  swing_apex_height: 0.10
/**:
  ros__parameters: {}
