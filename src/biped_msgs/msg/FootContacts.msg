# Ground truth from the simulator (evaluation only: no controller subscribes): the contact force the terrain
# exerts on each foot, from MuJoCo's contact solver, published by sim_node on /ground_truth/foot_contact.
std_msgs/Header header          # stamp = sim time of the tick
uint64 tick                     # sim tick (1 ms)
bool[2] in_contact              # [left, right]: normal (z) force above contact_threshold
geometry_msgs/Vector3[2] force  # N, world frame, total force of the terrain on the foot [left, right]
float64 contact_threshold       # N
