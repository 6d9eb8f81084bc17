"""cmd_latency_node: how long a user's /cmd_vel takes to reach the MPC's plan (`biped bench realtime`).

A separate process, as a teleop in another terminal would be: it publishes geometry_msgs/Twist on /cmd_vel at
`rate` Hz, switching the forward command between 0 and `speed` every `step_period` s of wall time, `steps`
times (from `start_delay` s after the first /mpc/diagnostics), and subscribes /mpc/diagnostics, whose
`command` field is the filtered velocity command each plan tracks. Latency of a step = wall time
(time.monotonic) from the first /cmd_vel with the new value to the first /mpc/diagnostics whose forward
command moved towards it (the filter ramps it; the first plan that moved counts): the command's way through
DDS, the MPC's next period and its solve, and the diagnostics' way back. On shutdown it writes
``{"latencies_ms": [...], "steps": n, "unanswered": m}`` to ``out_json``.

Parameters: biped_bringup.bench_configs.CmdLatencyConfig.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import rclpy
from biped_ros.params import declare_config
from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from biped_bringup.bench_configs import CmdLatencyConfig
from biped_bringup.bench_probe_node import spin_then_write
from biped_msgs.msg import MpcDiagnostics

NODE_NAME = "cmd_latency"


class CmdLatencyNode(Node):
    """Command steps out, the plan's command back (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        p = declare_config(self, CmdLatencyConfig)
        self.p = p
        self.pub = self.create_publisher(Twist, "/cmd_vel", 10)
        self.create_subscription(MpcDiagnostics, "/mpc/diagnostics", self.on_diag,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.msg = Twist()
        self.target = 0.0
        self.first_diag: float | None = None
        self.next_step: float | None = None
        self.pending: tuple[float, float, float] | None = None  # (wall time, command before, target)
        self.plan_cmd = 0.0  # the forward command of the newest plan
        self.latencies: list[float] = []
        self.steps = self.unanswered = 0
        self.create_timer(1.0 / p.rate, self.on_timer)

    def on_diag(self, msg: MpcDiagnostics) -> None:
        now = time.monotonic()
        if self.first_diag is None:
            self.first_diag = now
            self.next_step = now + self.p.start_delay
        self.plan_cmd = float(msg.command[0])
        if self.pending is not None:
            t0, before, target = self.pending
            if (self.plan_cmd - before) * (target - before) > 0:  # moved towards the new target
                self.latencies.append((now - t0) * 1e3)
                self.pending = None

    def on_timer(self) -> None:
        now = time.monotonic()
        if self.next_step is not None and now >= self.next_step and self.steps < self.p.steps:
            if self.pending is not None:
                self.unanswered += 1  # the previous step never showed within a step period
            self.target = self.p.speed if self.target == 0.0 else 0.0
            self.pending = (now, self.plan_cmd, self.target)
            self.steps += 1
            self.next_step = now + self.p.step_period
        self.msg.linear.x = self.target
        self.pub.publish(self.msg)

    def write(self) -> None:
        Path(self.p.out_json).write_text(json.dumps({"latencies_ms": self.latencies, "steps": self.steps,
                                                     "unanswered": self.unanswered}))


def main() -> None:
    rclpy.init()
    node = CmdLatencyNode()
    spin_then_write(node, node.p.wall_limit)


if __name__ == "__main__":
    main()
