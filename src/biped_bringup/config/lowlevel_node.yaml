# 1 kHz low level: stance tau = -J^T [F; M] (eq. 22-23), swing Cartesian PD (eq. 25-27).
/lowlevel_node:
  ros__parameters:
    sync: lockstep                 # lockstep | realtime
    mpc_dt: 0.03                   # s, must match mpc_node
    kp_swing: [1000.0, 1000.0, 1000.0]  # N/m, swing foot stiffness (world x y z)
    kd_swing: [25.0, 25.0, 25.0]     # N s/m
    kp_foot_rot: 15.0              # N m/rad, swing foot pitch/yaw
    kd_foot_rot: 0.5               # N m s/rad
    torque_limit: 33.5             # N m, output clamp
    safe_damping: 1.0              # N m s/rad, joint damping of the safe mode
    soft_speed_limit: 15.0         # rad/s, a joint faster than this is braked ...
    speed_brake: 5.0               # N m s/rad ... in swing by this damping on the excess (actuators: 21 rad/s)
    stance_speed_brake: 10.0       # N m s/rad, the same brake on stance joints (a foot pivoting on a stair edge)
    max_plan_age: 90               # ticks (3 MPC periods) before the safe mode
    plan_wait_timeout: 0.5         # s wall, longest lockstep wait for the plan of an MPC tick
    state_timeout: 0.05            # s wall, realtime: state silence that trips the safe mode
    swing_apex_height: 0.08        # m, must match mpc_node
    swing_apex_phase: 0.4
    swing_apex_hold: 0.0           # fraction of the swing held at the apex before the descent
    swing_feedforward: 1.0         # gain of the swing leg's inverse-dynamics feedforward (M ddq + h)
    feedforward_damping: 0.05      # damping of that feedforward's pseudo-inverse
