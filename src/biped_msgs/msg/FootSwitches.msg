# The feet's contact switches: a sensor of the robot, published by sim_node on /foot_switches with every
# tick's joint states when the shared parameter foot_switches is true. estimator_node joins it by stamp and
# passes it on in /state_estimate's foot_switch; lowlevel_node's late reach reads it there.
std_msgs/Header header          # stamp = sim time of the tick
bool[2] pressed                 # [left, right]: the foot's normal (z) contact force above threshold
float64 threshold               # N
