# Parameters of biped_sim's sim_node (see src/biped_sim/biped_sim/sim_node.py).
# Start: ros2_ws/install/biped_sim/lib/biped_sim/sim_node --ros-args --params-file src/biped_bringup/config/sim_node.yaml
/sim_node:
  ros__parameters:
    sync: lockstep              # lockstep | realtime
    lockstep_timeout: 1.0       # s wall: wait this long for a tick's /joint_command, then step anyway (counted); 0 = never
    terrain_file: ""            # terrain YAML path ('' = flat floor), e.g. src/biped_bringup/config/terrain_paper_stairs.yaml
    imu_noise_orientation: 0.0  # rad, std dev of a random small rotation of the IMU orientation
    imu_noise_gyro: 0.0         # rad/s, std dev of the gyro noise (body frame)
    imu_noise_accel: 0.0        # m/s^2, std dev of the accelerometer noise (body frame)
    seed: 0                     # seed of the IMU noise generator
    pushes: ""                  # '' or YAML/JSON list of {t: s, force: [N, N, N] world frame, duration: s}, or a file path
    fall_height: 0.25           # m, trunk CoM height below which the robot has fallen (standing: 0.5 m)
    fall_tilt_deg: 60.0         # deg, trunk tilt from vertical beyond which the robot has fallen
    hold_last_valid: true       # a refused command applies the last valid one (false: zero torque)
    render_video: ""            # MP4 path of a headless rendering ('' = off); costs ~30-40 ms wall per frame
    render_fps: 30.0            # frames per second of sim time in the video
    duration: 0.0               # s of sim time, then a "done" event on /sim/events and exit 0 (0 = run forever)
    diagnostics_period: 0.1     # s of sim time between /diagnostics messages (10 Hz)
