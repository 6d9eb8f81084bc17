# State estimator: IMU orientation + linear KF on stance-foot kinematics (never reads ground truth).
/estimator_node:
  ros__parameters:
    sync: lockstep            # lockstep | realtime
    mpc_dt: 0.03              # s, must match mpc_node (contact timing comes from /gait_state)
    accel_noise: 0.5          # m/s^2, IMU acceleration noise std (process)
    kin_pos_noise: 0.003      # m, foot kinematics noise std
    kin_vel_noise: 0.05       # m/s, stance foot velocity noise std
    gait_wait_timeout: 0.5    # s wall, longest lockstep wait for /gait_state
    use_ground_truth: false   # DEBUG ONLY: publish the simulator's ground truth as the estimate
