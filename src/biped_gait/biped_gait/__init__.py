"""Gait scheduler, foot placement and swing trajectories (ROS-free core)."""
