# rosbag2 (MCAP) recorder. Topics default to the whole graph; list them here to record fewer.
/recorder_node:
  ros__parameters:
    bag_path: ""               # output bag folder ('' = ./bag_<wall time>)
    segment_seconds: 2.0       # s of sim time per MCAP segment (a SIGKILL loses at most the open one)
    segment_wall_seconds: 2.0  # s wall per segment at most
    reliable: true             # reliable (true) or best-effort subscriptions
    depth: 20000               # subscription queue depth: 20 s of a 1 kHz topic, so a recorder that falls
                               # behind for a while (start-up, a slow segment roll) loses nothing
