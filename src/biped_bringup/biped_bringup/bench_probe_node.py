"""bench_probe_node: the observer of `biped bench graph` (bench_graph.py).

Subscribes raw (no deserialization) to /joint_states and /joint_command and notes, per tick k (from the
header stamp, which both carry = k ms), the wall time (time.monotonic, s) at which it first received the
state of tick k and the command answering it. On shutdown (SIGINT/SIGTERM from the launcher, or after
``wall_limit`` s) it writes ``{"state": {k: t}, "command": {k: t}}`` to ``out_json``.

Parameters: biped_bringup.bench_configs.ProbeConfig (out_json, required; wall_limit).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import rclpy
from biped_ros.params import declare_config
from biped_ros.stamps import raw_header_tick
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from biped_bringup.bench_configs import ProbeConfig
from biped_msgs.msg import JointCommand

NODE_NAME = "bench_probe"


class BenchProbeNode(Node):
    """First-arrival wall times of each tick's state and command (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        p = declare_config(self, ProbeConfig)
        self.out_json, self.wall_limit = p.out_json, p.wall_limit
        self.state: dict[int, float] = {}
        self.command: dict[int, float] = {}
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        self.create_subscription(JointState, "/joint_states", self.on_state, qos, raw=True)
        self.create_subscription(JointCommand, "/joint_command", self.on_command, qos, raw=True)

    def on_state(self, data: bytes) -> None:
        self.state.setdefault(raw_header_tick(data), time.monotonic())

    def on_command(self, data: bytes) -> None:
        self.command.setdefault(raw_header_tick(data), time.monotonic())

    def write(self) -> None:
        Path(self.out_json).write_text(json.dumps({"state": self.state, "command": self.command}))


def spin_then_write(node, wall_limit: float) -> None:
    """The benchmark nodes' main loop: spin `node` until the launcher stops it (the sim finished) or
    `wall_limit` s passed, then `node.write()` its results, destroy it and shut rclpy down."""
    t_end = time.monotonic() + wall_limit
    try:
        while rclpy.ok() and time.monotonic() < t_end:  # until the launcher stops it (the sim finished)
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.write()
        node.destroy_node()
        rclpy.try_shutdown()


def main() -> None:
    rclpy.init()
    node = BenchProbeNode()
    spin_then_write(node, node.wall_limit)


if __name__ == "__main__":
    main()
