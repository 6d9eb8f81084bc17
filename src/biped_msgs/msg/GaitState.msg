std_msgs/Header header
uint64 tick                     # sim tick this schedule was computed at
string gait                     # stand | walk | hop | run
float64 cycle_time              # s, gait cycle
float64 phase                   # [0, 1), phase in the gait cycle
bool[2] contact                 # [left, right] scheduled stance now
float64[2] swing_phase          # [0, 1] progress of the current swing (0 in stance)
uint8[] horizon_contact         # row-major (horizon, 2): 1 = stance, for the MPC horizon
geometry_msgs/Point[2] liftoff  # m, world: swing start position of each foot
geometry_msgs/Point[2] touchdown   # m, world: planned touch-down position of each foot
float64[2] touchdown_yaw        # rad, planned foot yaw at touch-down
float64[2] swing_start          # s, sim time the current swing began
float64[2] swing_duration       # s
float64 apex_height             # m, swing apex above the higher of liftoff and touchdown
string auth                     # run MAC (biped_core.authority): keyed hash of topic, tick and content; "" unsigned
