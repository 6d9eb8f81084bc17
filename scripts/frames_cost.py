"""CPU cost of sim_node's /tf (fill and publish one TFMessage, no subscriber) and of what use_sim_time adds
to a node per /clock message (deserialize + rclpy's TimeSource callback), timed in-process.

    source scripts/env.sh && python scripts/frames_cost.py
"""

from __future__ import annotations

import time

import rclpy
from biped_ros.frames import TfPublisher
from biped_sim.robot_model import load
from biped_sim.urdf import KinematicTree, robot_urdf
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

N = 5000


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("frames_cost", parameter_overrides=[Parameter("use_sim_time", value=True)])
    model, data, _ = load()
    tf = TfPublisher(node, robot_urdf(), KinematicTree(model), 1)
    t0 = time.process_time()
    for k in range(N):
        tf.maybe_publish(k, data.qpos[:3], data.qpos[3:7], data.qpos)
    per_msg = (time.process_time() - t0) / N
    t0 = time.process_time()
    for _ in range(N):
        tf.tree.transforms(data.qpos)
    kin = (time.process_time() - t0) / N
    print(f"/tf: {per_msg * 1e6:.0f} us CPU per message ({len(tf.m_tf.transforms)} transforms; "
          f"{kin * 1e6:.0f} us of it the joint transforms)")
    raw = serialize_message(Clock())
    source = node._time_source  # rclpy's TimeSource: its /clock callback sets the node's ROS time
    t0 = time.process_time()
    for _ in range(N):
        source.clock_callback(deserialize_message(raw, Clock))
    print(f"/clock with use_sim_time: {(time.process_time() - t0) / N * 1e6:.1f} us CPU per message in "
          "Python (the DDS delivery and the extra wake-up of the node come on top)")
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
