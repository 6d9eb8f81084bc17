"""mpc_node: every MPC period of sim time, /state_estimate + /cmd_vel + posture + gait -> /foot_wrenches,
/gait_state and /mpc/diagnostics. Thin shell around biped_mpc.planner.LocomotionPlanner."""

from __future__ import annotations

import math

import numpy as np
import rclpy
from biped_gait.gait import GAITS
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, Vector3
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from biped_mpc.command import CommandFilter
from biped_mpc.controller import mpc_period_ticks
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.params import command_config, planner_config
from biped_mpc.planner import LocomotionPlanner
from biped_mpc.ros_io import (
    CONTROL_QOS,
    NODE_OPTIONS,
    declare,
    diagnostic_array,
    fast_publisher,
    fast_subscription,
    msg_to_estimate,
    plan_to_msgs,
    raw_header_tick,
    spin_node,
    tick_to_stamp,
)
from biped_msgs.msg import BipedState, FootWrenches, GaitState, MpcDiagnostics


class MpcNode(Node):
    def __init__(self) -> None:
        super().__init__("mpc_node", **NODE_OPTIONS)
        self.cfg = planner_config(lambda name, default, desc: declare(self, name, default, desc))
        self.cmd_cfg = command_config(lambda name, default, desc: declare(self, name, default, desc))
        self.period = mpc_period_ticks(self.cfg.mpc.dt, 0.001)
        self.planner = LocomotionPlanner(self.cfg, BipedKinematics())
        self.cmd = CommandFilter(self.cmd_cfg)
        self.posture = np.zeros(2)
        self.t_now = 0.0
        self.fw, self.gs, self.diag = FootWrenches(), GaitState(), MpcDiagnostics()
        self.last_tick = -1
        self.updates = self.failures = 0
        self.fw_pub = fast_publisher(self, FootWrenches, "/foot_wrenches", CONTROL_QOS)
        self.gs_pub = fast_publisher(self, GaitState, "/gait_state", CONTROL_QOS)
        self.diag_pub = fast_publisher(self, MpcDiagnostics, "/mpc/diagnostics", CONTROL_QOS)
        self.ros_diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        # raw: only one estimate in `period` is used, so the others are never deserialized
        self.create_subscription(BipedState, "/state_estimate", self.on_raw_state, CONTROL_QOS, raw=True,
                                 event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
        fast_subscription(self, Twist, "/cmd_vel", self.on_cmd, 10)
        fast_subscription(self, Vector3, "/posture_cmd", self.on_posture, 10)
        fast_subscription(self, String, "/gait_cmd", self.on_gait, 10)
        self.create_timer(1.0, self.on_diag_timer)

    def on_cmd(self, msg: Twist) -> None:
        if not self.cmd.receive(self.t_now, msg.linear.x, msg.linear.y, msg.angular.z):
            self.get_logger().warn("refused a non-finite /cmd_vel; keeping the last good command",
                                   throttle_duration_sec=2.0)

    def on_posture(self, msg: Vector3) -> None:
        roll, pitch = msg.x, msg.y
        if not (math.isfinite(roll) and math.isfinite(pitch)) or max(abs(roll), abs(pitch)) > 0.35:
            self.get_logger().warn(
                f"refused posture ({roll}, {pitch}) rad: must be finite and within 0.35 rad")
            return
        self.posture = np.array([roll, pitch])

    def on_gait(self, msg: String) -> None:
        if msg.data not in GAITS:
            self.get_logger().warn(f"refused gait {msg.data!r}: not one of {'|'.join(GAITS)}")
            return
        self.planner.request_gait(msg.data, self.t_now)

    def on_raw_state(self, data: bytes) -> None:
        tick = raw_header_tick(data)
        self.t_now = tick * 1e-3
        if tick % self.period == 0:
            self.on_state(deserialize_message(data, BipedState))

    def on_state(self, msg: BipedState) -> None:
        tick = int(msg.tick)
        self.t_now = tick * 1e-3
        if tick % self.period != 0:
            return
        if tick == self.last_tick:  # a re-published tick: publish the same answer again
            self.gs_pub.publish(self.gs)
            self.fw_pub.publish(self.fw)
            return
        est = msg_to_estimate(msg)
        if not est.is_finite():
            self.get_logger().error(f"non-finite state estimate at tick {tick}: skipped")
            return
        cmd = self.cmd.update(self.t_now)
        plan = self.planner.update(self.t_now, est, cmd, self.posture)
        res = self.planner.last_result
        plan_to_msgs(plan, self.cfg.mpc.model, self.fw, self.gs)
        self.gs_pub.publish(self.gs)
        self.fw_pub.publish(self.fw)
        d = self.diag
        tick_to_stamp(tick, d.header.stamp)
        d.tick, d.model = tick, int(self.cfg.mpc.model)
        d.success, d.status = bool(res.success), str(res.status)
        d.iterations = int(res.iterations)
        d.solve_time_ms, d.update_time_ms = float(res.solve_time_ms), float(res.update_time_ms)
        d.cost = float(res.cost) if math.isfinite(res.cost) else 0.0
        self.diag_pub.publish(d)
        self.updates += 1
        if not res.success:
            self.failures += 1
            self.get_logger().warn(
                f"MPC solve failed at tick {tick} ({res.status}): fallback wrench published",
                                   throttle_duration_sec=1.0)
        self.last_tick = tick

    def on_diag_timer(self) -> None:
        ok = self.failures == 0
        self.ros_diag_pub.publish(diagnostic_array(
            "mpc_node", max(self.last_tick, 0), ok, "ok" if ok else "solver failures",
            {"updates": self.updates, "failures": self.failures, "model": self.cfg.mpc.model,
             "gait": self.planner.gait.pattern.name, "cmd_refused": self.cmd.refused}))


def main() -> None:
    rclpy.init()
    spin_node(MpcNode())


if __name__ == "__main__":
    main()
