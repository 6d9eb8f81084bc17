"""MuJoCo simulator of the 10-DoF biped (1 ms step, lockstep or realtime) and its ROS 2 node."""
