"""lowlevel_node: on every /state_estimate (1 kHz of sim time) -> /joint_command, from the latest
/foot_wrenches + /gait_state. Thin shell around biped_mpc.lowlevel.LowLevelController.

Lockstep: on a tick that is a multiple of the MPC period it waits for the plan of that very tick before
answering (deterministic runs; biped_core.lockstep.PlanGate). Watchdogs: in lockstep, the plan of an MPC
tick not there within `plan_wait_timeout` s (a dead or stopped MPC or estimator) -> the old plan is dropped
and the safe mode (joint damping) holds until a new plan comes, so the low level damps within one MPC
period of sim time; a plan older than `max_plan_age` ticks (3 MPC periods) or, in realtime, no state for
`state_timeout` s -> safe mode too. Reported on /diagnostics; it recovers when data returns. It never
publishes a non-finite torque.

Input checks (biped_mpc.inputs via ros_io): a refused /state_estimate, /foot_wrenches or /gait_state is
dropped (counted per topic and cause in /diagnostics, logged throttled; biped_ros.refusals): it is never
offered to the gate, so the last valid plan stays and, in lockstep, the tick a refused message would have
answered is left to the gate's and the sim's timeouts (a stranger's copy of a tick never answers it). A
callback that raises anyway is a counted "exception" refusal and puts the controller in safe mode.

`local_state=True` (a controller_container with the estimator, biped_mpc.container): no /state_estimate
subscription; the estimator of the same process hands each estimate to `on_local_state` instead (the
BodyEstimate itself, as in the plain loop: no CDR, no input or MAC check, the process being its publisher).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from biped_core.authority import Authority
from biped_core.cdr import known_names
from biped_core.lockstep import PlanGate, PlanRelease, Verdict
from biped_core.ticks import period_ticks
from biped_ros.authority import verify, verify_fields
from biped_ros.diagnostics import REFUSALS_ERROR, DiagnosticsPublisher, Status, level_of
from biped_ros.node import (
    CONTROL_QOS,
    NODE_OPTIONS,
    STREAM_PUBLISHER_QOS,
    WALL_CLOCK,
    fast_publisher,
    fast_subscription,
    stream_qos,
)
from biped_ros.params import declare_config
from biped_ros.refusals import RefusalCounter
from biped_ros.spin import CLOCK_POLLED, spin_node
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from biped_mpc.controller_cdr import JointCommandCdr
from biped_mpc.inputs import plan_of
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.lowlevel import LowLevelController
from biped_mpc.params import LowLevelNodeConfig
from biped_mpc.ros_io import command_to_cdr, estimate_of_cdr, gait_half, wrenches_half
from biped_mpc.state import BodyEstimate, Plan
from biped_msgs.msg import BipedState, FootWrenches, GaitState, JointCommand


class LowLevelNode(Node):
    def __init__(self, local_state: bool = False, kinematics: BipedKinematics | None = None) -> None:
        """local_state: module docstring; kinematics: the leg kinematics to use (a composed controller
        shares one: biped_mpc.container); None: its own."""
        super().__init__("lowlevel_node", **NODE_OPTIONS)
        p = declare_config(self, LowLevelNodeConfig)
        self.cfg = p.lowlevel
        self.gate = PlanGate(period_ticks(p.mpc_dt), p.sync == "lockstep", p.plan_wait_timeout,
                             p.state_timeout, time.monotonic())
        self.kin = kinematics or BipedKinematics()
        self.names = self.kin.joint_names
        self.known_names = known_names(self.names)
        self.ctl = LowLevelController(self.cfg, self.kin)
        self.plan: Plan | None = None
        self.safe_entries = 0
        self.auth = Authority.from_env()  # the run MAC: /joint_command signed, plan and estimate checked
        # /joint_command as CDR bytes laid out once (biped_mpc.controller_cdr); the last one, for repeats
        self.cmd_cdr = JointCommandCdr(self.names, self.auth.mac_length)
        self.last_cmd: bytes | None = None
        self.pub = fast_publisher(self, JointCommand, "/joint_command", STREAM_PUBLISHER_QOS)
        self.diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        self.refusals = RefusalCounter(self.get_logger())
        # what a composed estimator calls (module docstring: local_state)
        self.on_local_state = self.refusals.guard("/state_estimate", self.offer_state, self.enter_safe)
        inputs: list[tuple[Any, str, Callable[[Any], None]]] = [
            (FootWrenches, "/foot_wrenches", self.on_wrenches), (GaitState, "/gait_state", self.on_gait)]
        if not local_state:
            inputs.insert(0, (BipedState, "/state_estimate", self.on_state))
        for msg_type, topic, callback in inputs:
            state = topic == "/state_estimate"
            qos = stream_qos(p.sync) if state else CONTROL_QOS  # realtime: newest only
            # raw: the 1 kHz estimate is read from its bytes (biped_core.cdr), no Python message object
            fast_subscription(self, msg_type, topic, self.refusals.guard(topic, callback, self.enter_safe),
                              qos, raw=state)
        self.diag = DiagnosticsPublisher(self.diag_pub, "lowlevel_node", self._status)
        self.create_timer(0.02, self.on_timer, clock=WALL_CLOCK)

    def _latest(self) -> int:
        """The newest tick this node has seen valid (the reference of the tick-lead check)."""
        return max(self.gate.last_tick, self.gate.plan_tick if self.gate.plan_tick is not None else -1)

    def on_wrenches(self, msg: FootWrenches) -> None:
        half = wrenches_half(msg, latest=self._latest())
        if not self.refusals.refused(half, "/foot_wrenches") and \
                not self.refusals.refused(verify(self.auth, "/foot_wrenches", msg), "/foot_wrenches"):
            self._take_plan(self.gate.offer_wrenches(half.tick, half))

    def on_gait(self, msg: GaitState) -> None:
        half = gait_half(msg, latest=self._latest())
        if not self.refusals.refused(half, "/gait_state") and \
                not self.refusals.refused(verify(self.auth, "/gait_state", msg), "/gait_state"):
            self._take_plan(self.gate.offer_gait(half.tick, half))

    def _take_plan(self, release: PlanRelease) -> None:
        if release.plan is not None:
            self.plan = plan_of(*release.plan)
        if release.state is not None:  # the state that waited for this plan
            self.answer(release.state.payload)

    def on_state(self, raw: bytes) -> None:
        read = estimate_of_cdr(raw, self.known_names, latest=self._latest())
        if self.refusals.refused(read, "/state_estimate"):
            return
        est, fields = read
        if self.refusals.refused(verify_fields(self.auth, fields), "/state_estimate"):
            return
        self.offer_state(est)

    def offer_state(self, est: BodyEstimate) -> None:
        """A checked estimate to the plan gate: answered now, held for its plan, or answered again."""
        verdict = self.gate.offer_state(est.tick, est, time.monotonic())
        if verdict is Verdict.REPEAT and self.last_cmd is not None:  # re-published tick: answer again
            self.pub.publish(self.last_cmd)
        elif verdict is Verdict.ANSWER:
            self.answer(est)

    def answer(self, est: BodyEstimate) -> None:
        was_safe = self.ctl.mode == LowLevelController.MODE_SAFE
        tau = self.ctl.step(est, self.plan)
        if self.ctl.mode == LowLevelController.MODE_SAFE and not was_safe:
            self.safe_entries += 1
            self.get_logger().warn(
                f"safe mode (joint damping) at tick {est.tick}: stale or invalid plan/state")
        if not self.refusals.check_finite("/joint_command", tau):  # publish the safe damping instead
            self.ctl.mode = LowLevelController.MODE_SAFE
            tau = self.ctl.safe_torques(est.dq)
            if not np.all(np.isfinite(tau)):
                tau = np.zeros(len(self.names))
        self.last_cmd = command_to_cdr(est.tick, tau, self.ctl.mode, self.cmd_cdr, self.auth)
        self.pub.publish(self.last_cmd)
        self.gate.answered(est.tick)
        self.diag.on_tick(est.tick)

    def enter_safe(self) -> None:
        """After an unexpected exception in a callback: joint damping until the next good answer."""
        if self.ctl.mode != LowLevelController.MODE_SAFE:
            self.safe_entries += 1
        self.ctl.mode = LowLevelController.MODE_SAFE

    def on_timer(self) -> None:
        now = time.monotonic()
        held = self.gate.poll(now)  # a state waiting past plan_wait_timeout
        if held is not None:
            if self.gate.lockstep and self.plan is not None:  # its plan never came: damp until one does
                self.get_logger().warn(f"no plan for MPC tick {held.tick} within the plan wait: dropping "
                                       f"the plan of tick {self.plan.tick}")
                self.plan = None
            self.answer(held.payload)
        if self.gate.state_silent(now):
            if self.ctl.mode != LowLevelController.MODE_SAFE:
                self.safe_entries += 1
                self.get_logger().warn("no state estimate: safe mode until data returns")
            self.ctl.mode = LowLevelController.MODE_SAFE
        self.diag.heartbeat()

    def _status(self) -> Status:
        normal = self.ctl.mode == LowLevelController.MODE_NORMAL
        n = self.refusals.total
        level, message = level_of({"safe mode": not normal, "plan timeouts": self.gate.timeouts > 0,
                                   "inputs refused": n >= REFUSALS_ERROR},
                                  {"safe mode entered before": self.safe_entries > 0,
                                   "inputs refused": n > 0})
        return level, message, {"tick": self.gate.last_tick, "mode": "normal" if normal else "safe_damping",
                                "safe_entries": self.safe_entries, "safe_ticks": self.ctl.safe_ticks,
                                "plan_timeouts": self.gate.timeouts, **self.refusals.values()}


def main() -> None:
    rclpy.init()
    spin_node(LowLevelNode(), polled=CLOCK_POLLED)  # use_sim_time: /clock polled (biped_ros.spin)


if __name__ == "__main__":
    main()
