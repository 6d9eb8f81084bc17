std_msgs/Header header          # stamp = sim time of the sensor data
uint64 tick                     # sim tick of the sensor data
string source                   # "kf" (estimator) | "ground_truth" (debug only)
geometry_msgs/Pose pose         # trunk pose in world (position m, orientation quaternion)
geometry_msgs/Vector3 linear_velocity   # m/s, world frame
geometry_msgs/Vector3 angular_velocity  # rad/s, world frame
string[] name                   # joint names (model order)
float64[] position              # rad
float64[] velocity              # rad/s
bool[2] foot_contact            # [left, right] contact the estimator assumed
bool[] foot_switch              # [left, right] the feet's contact switches at this tick (/foot_switches);
                                # empty: the robot runs without them (foot_switches false)
string auth                     # run MAC (biped_core.authority): keyed hash of topic, tick and content; "" unsigned
