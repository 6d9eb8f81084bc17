std_msgs/Header header
uint64 tick
uint8 model
bool success                    # solver converged; false -> fallback wrench published
string status                   # solver status text
int32 iterations
float64 solve_time_ms           # QP solve only, ms (wall)
float64 update_time_ms          # whole MPC update: build + solve, ms (wall)
float64 cost                    # QP objective
float64[3] command              # the filtered velocity command this plan tracks: vx, vy (m/s, yaw frame), wz (rad/s)
float64 delay_compensation_ms   # realtime: the plan was made for the estimate's tick + this delay (0 in lockstep)
