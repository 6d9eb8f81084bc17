std_msgs/Header header          # stamp = sim time of the state this answers
uint64 tick                     # sim tick (1 ms) of the state this answers
uint8 model                     # simplified dynamics model used: 1 | 2 | 3
bool valid                      # false: the solve failed and these are the documented fallback wrenches
FootWrench[2] feet              # [left, right]
string auth                     # run MAC (biped_core.authority): keyed hash of topic, tick and content; "" unsigned
