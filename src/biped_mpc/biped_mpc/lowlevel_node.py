"""lowlevel_node: on every /state_estimate (1 kHz of sim time) -> /joint_command, from the latest
/foot_wrenches + /gait_state. Thin shell around biped_mpc.lowlevel.LowLevelController.

Lockstep: on a tick that is a multiple of the MPC period it waits for the plan of that very tick before
answering (deterministic runs). Watchdogs: a plan older than `max_plan_age` ticks (3 MPC periods) or, in
realtime, no state for `state_timeout` s -> safe mode (joint damping), reported on /diagnostics; it recovers
when data returns. It never publishes a non-finite torque.
"""

from __future__ import annotations

import time

import numpy as np
import rclpy
from biped_core.ticks import period_ticks
from biped_ros.diagnostics import diagnostic_array
from biped_ros.node import CONTROL_QOS, NODE_OPTIONS, fast_publisher, fast_subscription
from biped_ros.spin import spin_node
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from biped_mpc.kinematics import BipedKinematics
from biped_mpc.lowlevel import LowLevelController
from biped_mpc.params import lowlevel_config
from biped_mpc.ros_io import command_msg, declare, msg_to_estimate, msgs_to_plan
from biped_msgs.msg import BipedState, FootWrenches, GaitState, JointCommand


class LowLevelNode(Node):
    def __init__(self) -> None:
        super().__init__("lowlevel_node", **NODE_OPTIONS)
        self.cfg = lowlevel_config(lambda name, default, desc: declare(self, name, default, desc))
        self.lockstep = declare(self, "sync", "lockstep", "lockstep | realtime") == "lockstep"
        self.period = period_ticks(declare(self, "mpc_dt", 0.03, "s, MPC period"))
        self.plan_wait = declare(self, "plan_wait_timeout", 0.5, "s wall, longest lockstep wait for a plan")
        self.state_timeout = declare(self, "state_timeout", 0.05,
                                     "s wall, realtime: state silence -> safe mode")
        self.kin = BipedKinematics()
        self.names = self.kin.joint_names
        self.ctl = LowLevelController(self.cfg, self.kin)
        self.fw: dict[int, FootWrenches] = {}
        self.gs: dict[int, GaitState] = {}
        self.plan = None
        self.pending: BipedState | None = None
        self.pending_since = 0.0
        self.last_state_wall = time.monotonic()
        self.last_tick = -1
        self.plan_timeouts = 0
        self.safe_entries = 0
        self.cmd = JointCommand()
        self.pub = fast_publisher(self, JointCommand, "/joint_command", CONTROL_QOS)
        self.diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        fast_subscription(self, BipedState, "/state_estimate", self.on_state, CONTROL_QOS)
        fast_subscription(self, FootWrenches, "/foot_wrenches", self.on_wrenches, CONTROL_QOS)
        fast_subscription(self, GaitState, "/gait_state", self.on_gait, CONTROL_QOS)
        self.create_timer(0.02, self.on_timer)
        self._diag_count = 0

    def on_wrenches(self, msg: FootWrenches) -> None:
        self.fw[int(msg.tick)] = msg
        self._take_plan()

    def on_gait(self, msg: GaitState) -> None:
        self.gs[int(msg.tick)] = msg
        self._take_plan()

    def _take_plan(self) -> None:
        ready = sorted(set(self.fw) & set(self.gs))
        if not ready:
            return
        k = ready[-1]
        self.plan = msgs_to_plan(self.fw[k], self.gs[k])
        for buf in (self.fw, self.gs):
            for old in [t for t in buf if t <= k]:
                del buf[old]
        if self.pending is not None and self.plan.tick >= int(self.pending.tick):
            msg, self.pending = self.pending, None
            self.answer(msg)

    def on_state(self, msg: BipedState) -> None:
        self.last_state_wall = time.monotonic()
        tick = int(msg.tick)
        if tick == self.last_tick:  # re-published tick: answer again
            self.pub.publish(self.cmd)
            return
        # lockstep: every MPC tick waits for its own plan; realtime: only the very first state waits (the sim
        # holds at tick 0 until the first command), so the controller never starts in the safe mode
        needs_plan = (self.lockstep and tick % self.period == 0) or self.plan is None
        if needs_plan and (self.plan is None or self.plan.tick < tick):
            self.pending, self.pending_since = msg, time.monotonic()
            return
        self.answer(msg)

    def answer(self, msg: BipedState) -> None:
        was_safe = self.ctl.mode == LowLevelController.MODE_SAFE
        tau = self.ctl.step(msg_to_estimate(msg), self.plan)
        if self.ctl.mode == LowLevelController.MODE_SAFE and not was_safe:
            self.safe_entries += 1
            self.get_logger().warn(
                f"safe mode (joint damping) at tick {msg.tick}: stale or invalid plan/state")
        if not np.all(np.isfinite(tau)):
            tau = np.zeros(10)
        command_msg(int(msg.tick), self.names, tau, self.ctl.mode, self.cmd)
        self.pub.publish(self.cmd)
        self.last_tick = int(msg.tick)

    def on_timer(self) -> None:
        now = time.monotonic()
        if self.pending is not None and now - self.pending_since > self.plan_wait:
            self.plan_timeouts += 1
            msg, self.pending = self.pending, None
            self.answer(msg)
        if not self.lockstep and now - self.last_state_wall > self.state_timeout and self.last_tick >= 0:
            if self.ctl.mode != LowLevelController.MODE_SAFE:
                self.safe_entries += 1
                self.get_logger().warn("no state estimate: safe mode until data returns")
            self.ctl.mode = LowLevelController.MODE_SAFE
        self._diag_count += 1
        if self._diag_count % 5 == 0:
            ok = self.ctl.mode == LowLevelController.MODE_NORMAL
            self.diag_pub.publish(diagnostic_array(
                "lowlevel_node", max(self.last_tick, 0), ok, "ok" if ok else "safe mode",
                {"tick": self.last_tick, "mode": "normal" if ok else "safe_damping",
                 "safe_entries": self.safe_entries, "safe_ticks": self.ctl.safe_ticks,
                 "plan_timeouts": self.plan_timeouts}))


def main() -> None:
    rclpy.init()
    spin_node(LowLevelNode())


if __name__ == "__main__":
    main()
