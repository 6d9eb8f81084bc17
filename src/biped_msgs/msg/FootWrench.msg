# Wrench the MPC asks one foot to apply on the ground-reaction side (ground on robot), at the foot contact point.
string name                     # "left" | "right"
bool in_contact                 # stance in the MPC's first horizon step
geometry_msgs/Vector3 force     # N, world frame
geometry_msgs/Vector3 moment    # N m, world frame, about the foot contact point (site <name>_foot)
float64 moment_y                # N m, model-3 My: about the lateral axis of the foot yaw frame
float64 moment_z                # N m, model-3 Mz: about the vertical axis
float64 foot_yaw                # rad, yaw of the frame moment_y / moment_z are expressed in
