std_msgs/Header header          # stamp = sim time of the state this answers
uint64 tick                     # sim tick (1 ms) of the state this answers
string[] name                   # joint names (model order)
float64[] effort                # N m, joint torques
uint8 MODE_NORMAL=0
uint8 MODE_SAFE_DAMPING=1
uint8 mode                      # MODE_NORMAL or MODE_SAFE_DAMPING (watchdog tripped)
string auth                     # run MAC (biped_core.authority): keyed hash of topic, tick and content; "" unsigned
