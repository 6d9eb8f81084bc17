"""Force-and-moment-based MPC, state estimator and low-level joint control, with their ROS 2 nodes."""
