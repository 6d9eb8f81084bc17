# Force-and-moment MPC (Li & Nguyen, Sections III-V). One set of parameters for every gait.
/mpc_node:
  ros__parameters:
    model: 3                 # simplified dynamics model: 1 (toe+heel forces) | 2 (F + 3-D M) | 3 (F + My, Mz)
    gait: stand              # stand | walk | hop | run (changes at runtime on /gait_cmd)
    horizon: 10              # MPC steps
    mpc_dt: 0.03             # s, MPC step and update period (30 ticks of 1 ms)
    cycle_time: 0.30         # s, gait cycle
    height: 0.50             # m, trunk CoM above the stance feet
    mu: 0.5                  # friction coefficient of the pyramid (the authors' later code)
    fz_min: 1.0              # N, least normal force of a stance foot
    fz_max: 250.0            # N, largest normal force of a stance foot
    torque_limit: 33.5       # N m, |J^T u| bound inside the QP (Unitree A1)
    torque_constraint: true  # eq. (16) in the QP
    # state weights: roll pitch yaw, x y z, wx wy wz, vx vy vz (paper Section V)
    q_weights: [100.0, 100.0, 20.0, 50.0, 50.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    r_weight: 1.0e-5         # input weight per N^2 and (N m)^2
    qp_solver: daqp          # daqp (default: exact, meets the 1 ms p99 QP target) | osqp (see README Benchmarks)
    placement_velocity_gain: 0.10  # s, k in p_td = p_hip + v T/2 + k (v - v_cmd)
    placement_max_offset: 0.25     # m, foot target clamp around the hip
    placement_lateral_inset: 0.03  # m, foot target shifted toward the body centre line
    placement_ki: 0.1              # m per (m/s s), integral of the velocity error in the placement
    leg_momentum: true             # predict the legs' angular momentum from the planned foot motion and give
                                   # the MPC the trunk rotation it causes (biped_mpc/leg_momentum.py)
    inertia: [0.0443, 0.0535, 0.0214]  # kg m^2, body inertia of the model (paper Table I)
    attitude_ki: 2.0               # 1/s, integral action on roll/pitch (legs' weight is outside the model)
    attitude_int_limit: 0.2        # rad, clamp of that integral's reference shift (at 1.6 m/s it settles at 0.20;
                                   # a 0.10 clamp left the trunk 5-9 deg nose-down at 1.6-2.0 m/s; 0.3: the
                                   # forward hop fell)
    swing_apex_height: 0.08        # m, apex above the higher of lift-off and touch-down
    swing_apex_phase: 0.4          # swing phase at the apex
    swing_apex_hold: 0.0           # fraction of the swing held at the apex before the descent
    max_vx: 2.0              # m/s, /cmd_vel clamp
    max_vy: 0.5              # m/s
    max_wz: 1.5              # rad/s
    max_accel: [1.5, 1.0, 3.0]   # m/s^2, m/s^2, rad/s^2 command acceleration limit
    cmd_timeout: 1.0         # s of sim time without /cmd_vel -> command ramps to zero
    scripted_commands: false # lockstep: wait at each MPC tick for /cmd_vel_stamped and /posture_cmd_stamped samples
                             # covering it (biped run sets true: its runs then do not depend on message timing)
    scripted_wait_timeout: 0.2  # s wall, longest such wait (10x at tick 0, for discovery; below lowlevel_node's
                                # plan_wait_timeout, so the plan still comes first); counted in /diagnostics
