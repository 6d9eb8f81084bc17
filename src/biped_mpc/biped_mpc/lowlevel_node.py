"""lowlevel_node: on every /state_estimate (1 kHz of sim time) -> /joint_command, from the latest
/foot_wrenches + /gait_state. Thin shell around biped_mpc.lowlevel.LowLevelController.

Lockstep: on a tick that is a multiple of the MPC period it waits for the plan of that very tick before
answering (deterministic runs; biped_core.lockstep.PlanGate). Watchdogs: a plan older than `max_plan_age`
ticks (3 MPC periods) or, in realtime, no state for `state_timeout` s -> safe mode (joint damping), reported
on /diagnostics; it recovers when data returns. It never publishes a non-finite torque.
"""

from __future__ import annotations

import time

import numpy as np
import rclpy
from biped_core.lockstep import PlanGate, PlanRelease, Verdict
from biped_core.ticks import period_ticks
from biped_ros.diagnostics import diagnostic_array
from biped_ros.node import CONTROL_QOS, NODE_OPTIONS, fast_publisher, fast_subscription, stream_qos
from biped_ros.params import declare_config
from biped_ros.spin import spin_node
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from biped_mpc.kinematics import BipedKinematics
from biped_mpc.lowlevel import LowLevelController
from biped_mpc.params import LowLevelNodeConfig
from biped_mpc.ros_io import command_msg, msg_to_estimate, msgs_to_plan
from biped_msgs.msg import BipedState, FootWrenches, GaitState, JointCommand


class LowLevelNode(Node):
    def __init__(self) -> None:
        super().__init__("lowlevel_node", **NODE_OPTIONS)
        p = declare_config(self, LowLevelNodeConfig)
        self.cfg = p.lowlevel
        self.gate = PlanGate(period_ticks(p.mpc_dt), p.sync == "lockstep", p.plan_wait_timeout,
                             p.state_timeout, time.monotonic())
        self.kin = BipedKinematics()
        self.names = self.kin.joint_names
        self.ctl = LowLevelController(self.cfg, self.kin)
        self.plan = None
        self.safe_entries = 0
        self.cmd = JointCommand()
        self.pub = fast_publisher(self, JointCommand, "/joint_command", CONTROL_QOS)
        self.diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        fast_subscription(self, BipedState, "/state_estimate", self.on_state, stream_qos(p.sync))
        fast_subscription(self, FootWrenches, "/foot_wrenches", self.on_wrenches, CONTROL_QOS)
        fast_subscription(self, GaitState, "/gait_state", self.on_gait, CONTROL_QOS)
        self.create_timer(0.02, self.on_timer)
        self._diag_count = 0

    def on_wrenches(self, msg: FootWrenches) -> None:
        self._take_plan(self.gate.offer_wrenches(int(msg.tick), msg))

    def on_gait(self, msg: GaitState) -> None:
        self._take_plan(self.gate.offer_gait(int(msg.tick), msg))

    def _take_plan(self, release: PlanRelease) -> None:
        if release.plan is not None:
            self.plan = msgs_to_plan(*release.plan)
        if release.state is not None:  # the state that waited for this plan
            self.answer(release.state.payload)

    def on_state(self, msg: BipedState) -> None:
        verdict = self.gate.offer_state(int(msg.tick), msg, time.monotonic())
        if verdict is Verdict.REPEAT:  # re-published tick: answer again
            self.pub.publish(self.cmd)
        elif verdict is Verdict.ANSWER:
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
        self.gate.answered(int(msg.tick))

    def on_timer(self) -> None:
        now = time.monotonic()
        held = self.gate.poll(now)  # a state waiting past plan_wait_timeout: answer with the plan there is
        if held is not None:
            self.answer(held.payload)
        if self.gate.state_silent(now):
            if self.ctl.mode != LowLevelController.MODE_SAFE:
                self.safe_entries += 1
                self.get_logger().warn("no state estimate: safe mode until data returns")
            self.ctl.mode = LowLevelController.MODE_SAFE
        self._diag_count += 1
        if self._diag_count % 5 == 0:
            ok = self.ctl.mode == LowLevelController.MODE_NORMAL
            tick = self.gate.last_tick
            self.diag_pub.publish(diagnostic_array(
                "lowlevel_node", max(tick, 0), ok, "ok" if ok else "safe mode",
                {"tick": tick, "mode": "normal" if ok else "safe_damping",
                 "safe_entries": self.safe_entries, "safe_ticks": self.ctl.safe_ticks,
                 "plan_timeouts": self.gate.timeouts}))


def main() -> None:
    rclpy.init()
    spin_node(LowLevelNode())


if __name__ == "__main__":
    main()
