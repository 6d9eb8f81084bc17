"""relay_node: one link of the bare relay chain that `biped bench graph` measures as the DDS floor.

Three processes, no work at all, the same message traffic per tick as the lockstep graph's critical path:
  source  publishes /relay/joint_states (sensor_msgs/JointState, 10 joints, stamp = tick k) and, when the
          /relay/command of tick k comes back, the joint states of tick k + 1;
  state   /relay/joint_states -> /relay/state (std_msgs/Float64MultiArray: [k, q (10), dq (10)]);
  command /relay/state -> /relay/command (Float64MultiArray: [k, tau (10)]).
Reliable, keep-last 10, rclpy's own executor (`rclpy.spin`): what a plain rclpy graph gets on this machine;
with `spin: lean` the graph nodes' own loop (biped_ros.spin.spin) instead: what this project's nodes could
reach with no work.
The source stops after `ticks` round trips and writes {"ticks": n, "wall_s": t, "t0": ..., "t1": ...}
(time.monotonic) to `out_json`. Parameters: biped_bringup.bench_configs.RelayConfig.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import rclpy
from biped_core.ticks import sec_nanosec_to_tick, tick_to_sec_nanosec
from biped_ros.params import declare_config
from biped_ros.spin import spin
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from biped_bringup.bench_configs import RelayConfig

QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
N_JOINTS = 10


class _Done(Exception):
    pass


class RelayNode(Node):
    def __init__(self) -> None:
        super().__init__("relay_node")
        self.cfg = declare_config(self, RelayConfig)
        role = self.cfg.role
        if role == "source":
            self.pub = self.create_publisher(JointState, "/relay/joint_states", QOS)
            self.create_subscription(Float64MultiArray, "/relay/command", self.on_command, QOS)
            self.js = JointState()
            self.js.name = [f"j{i}" for i in range(N_JOINTS)]
            self.js.position = [0.0] * N_JOINTS
            self.js.velocity = [0.0] * N_JOINTS
            self.tick = 0
            self.t0: float | None = None
            self.create_timer(0.1, self.kick)  # re-publish tick 0 until the chain answers (discovery)
        elif role == "state":
            self.pub = self.create_publisher(Float64MultiArray, "/relay/state", QOS)
            self.create_subscription(JointState, "/relay/joint_states", self.on_joints, QOS)
            self.out = Float64MultiArray()
        else:
            self.pub = self.create_publisher(Float64MultiArray, "/relay/command", QOS)
            self.create_subscription(Float64MultiArray, "/relay/state", self.on_state, QOS)
            self.out = Float64MultiArray()

    # source
    def publish_state(self) -> None:
        self.js.header.stamp.sec, self.js.header.stamp.nanosec = tick_to_sec_nanosec(self.tick)
        self.pub.publish(self.js)

    def kick(self) -> None:
        if self.t0 is None:
            self.publish_state()

    def on_command(self, msg: Float64MultiArray) -> None:
        if int(msg.data[0]) != self.tick:
            return  # an answer to a re-published tick 0
        if self.t0 is None:
            self.t0 = time.monotonic()
        self.tick += 1
        if self.tick > self.cfg.ticks:
            t1 = time.monotonic()
            Path(self.cfg.out_json).write_text(json.dumps(
                {"ticks": self.cfg.ticks, "wall_s": t1 - self.t0, "t0": self.t0, "t1": t1}))
            raise _Done()
        self.publish_state()

    # state and command
    def on_joints(self, msg: JointState) -> None:
        k = sec_nanosec_to_tick(msg.header.stamp.sec, msg.header.stamp.nanosec)
        self.out.data = [float(k), *msg.position, *msg.velocity]
        self.pub.publish(self.out)

    def on_state(self, msg: Float64MultiArray) -> None:
        self.out.data = [msg.data[0], *([0.0] * N_JOINTS)]
        self.pub.publish(self.out)


def main() -> None:
    rclpy.init()
    node = RelayNode()
    try:
        if node.cfg.spin == "lean":
            spin(node)
        else:
            rclpy.spin(node)
    except (_Done, KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
