"""mpc_node: every MPC period of sim time, /state_estimate/mpc_ticks (the estimator's estimates of the MPC's
ticks) + /cmd_vel + posture + gait -> /foot_wrenches,
/gait_state and /mpc/diagnostics. Thin shell around biped_mpc.planner.LocomotionPlanner.

Also /mpc/predicted_com (nav_msgs/Path, frame odom): the CoM positions the MPC predicts over its horizon,
published with each plan while someone subscribes (the live view, foxglove_node).

Commands: /cmd_vel (geometry_msgs/Twist) and /posture_cmd (Vector3, roll/pitch rad) apply when they arrive.
Scripted runs (`biped run`) send /cmd_vel_stamped (TwistStamped) and /posture_cmd_stamped (Vector3Stamped)
instead, each stamped with the sim time from which it applies: at MPC tick t every sample stamped <= t is
applied in stamp order, and with `scripted_commands: true` (lockstep runs) the node waits, at most
`scripted_wait_timeout` s wall, until samples stamped >= t have arrived on both, so the run does not depend on
when a message arrives (biped_mpc.command.StampedCommands, biped_core.lockstep.CommandWaitGate).

Input checks: an estimate whose raw header does not parse, whose stamp is out of range, that does not
deserialize or fails biped_mpc.inputs.check_estimate is dropped before the gate (the MPC tick it would have
answered is then left to the low level's plan_wait_timeout); non-finite or out-of-range commands and
postures, unknown or oversized gait names and out-of-range stamps are refused; every refusal is counted per
topic and cause in /diagnostics and logged throttled (biped_ros.refusals), and a callback that raises is a
counted "exception" refusal. A plan with a non-finite number is never published.

Realtime (`delay_compensation`): the sim does not wait for the plan, so the node plans at t + d from the
estimate predicted over d, the expected delay until the plan takes effect (this update's wall time in sim
time, averaged, plus 1 ms of transport; biped_mpc.delay); the plan's tick is then t + d. /diagnostics says
the last d (delay_compensation_ms)."""

from __future__ import annotations

import math
import time

import numpy as np
import rclpy
from biped_core.authority import Authority
from biped_core.cdr import known_names
from biped_core.lockstep import CommandWaitGate, Verdict
from biped_core.ticks import period_ticks, tick_to_seconds
from biped_core.validate import Refusal, cdr_stamp, stamp_tick, text
from biped_gait.gait import GAITS
from biped_ros.authority import sign, verify_fields
from biped_ros.diagnostics import REFUSALS_ERROR, DiagnosticsPublisher, Status, level_of
from biped_ros.node import (
    CONTROL_QOS,
    NODE_OPTIONS,
    SCRIPTED_COMMAND_QOS,
    WALL_CLOCK,
    fast_publisher,
    fast_subscription,
    stream_qos,
)
from biped_ros.params import declare_config
from biped_ros.refusals import RefusalCounter
from biped_ros.spin import CLOCK_POLLED, spin_node
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped, Vector3, Vector3Stamped
from nav_msgs.msg import Path
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import String

from biped_mpc.command import CommandFilter, StampedCommands
from biped_mpc.delay import DelayEstimate, SimRate, predict_estimate
from biped_mpc.inputs import BOUNDS, plan_is_finite
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.params import MpcNodeConfig
from biped_mpc.planner import LocomotionPlanner
from biped_mpc.ros_io import estimate_of_cdr, plan_to_msgs, predicted_path_msg, solve_diagnostics_msg
from biped_mpc.state import BodyEstimate
from biped_msgs.msg import BipedState, FootWrenches, GaitState, MpcDiagnostics

STATE_TOPIC = "/state_estimate/mpc_ticks"


class MpcNode(Node):
    def __init__(self, kinematics: BipedKinematics | None = None) -> None:
        """kinematics: the leg kinematics to use (a composed controller shares one: biped_mpc.container);
        None: its own."""
        super().__init__("mpc_node", **NODE_OPTIONS)
        p = declare_config(self, MpcNodeConfig)
        self.cfg, self.cmd_cfg = p.planner, p.command
        period = period_ticks(self.cfg.mpc.dt)
        kin = kinematics or BipedKinematics()
        self.names = kin.joint_names
        self.known_names = known_names(self.names)
        self.planner = LocomotionPlanner(self.cfg, kin)
        self.cmd = CommandFilter(self.cmd_cfg)
        self.posture = np.zeros(2)
        self.t_now = 0.0
        self.fw, self.gs, self.diag = FootWrenches(), GaitState(), MpcDiagnostics()
        self.auth = Authority.from_env()  # the run MAC of the plan (biped_ros.authority)
        self.updates = self.failures = 0
        # realtime: plan for when the plan takes effect (biped_mpc.delay); lockstep: the sim waits, d = 0
        self.compensate = p.sync == "realtime" and p.delay_compensation
        self.delay = DelayEstimate(max_delay=p.max_delay_compensation)
        self.rate = SimRate()
        self.applied: tuple[np.ndarray, np.ndarray] | None = None  # (wrenches (2, 6), contact (2,)) now sent
        self.delay_s = 0.0  # the d of the last plan
        self.fw_pub = fast_publisher(self, FootWrenches, "/foot_wrenches", CONTROL_QOS)
        self.gs_pub = fast_publisher(self, GaitState, "/gait_state", CONTROL_QOS)
        self.diag_pub = fast_publisher(self, MpcDiagnostics, "/mpc/diagnostics", CONTROL_QOS)
        self.ros_diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        # the predicted CoM positions of each solve (the live view draws them): computed only when subscribed
        self.path_pub = fast_publisher(self, Path, "/mpc/predicted_com", CONTROL_QOS)
        self.refusals = RefusalCounter(self.get_logger())
        guard = self.refusals.guard
        # the estimates of the MPC's ticks only (the estimator's /state_estimate/mpc_ticks), read from their
        # bytes (biped_core.cdr): one wake-up per MPC period, not one per tick
        fast_subscription(self, BipedState, STATE_TOPIC, guard(STATE_TOPIC, self.on_raw_state),
                          stream_qos(p.sync), raw=True)
        fast_subscription(self, Twist, "/cmd_vel", guard("/cmd_vel", self.on_cmd), 10)
        fast_subscription(self, Vector3, "/posture_cmd", guard("/posture_cmd", self.on_posture), 10)
        fast_subscription(self, String, "/gait_cmd", guard("/gait_cmd", self.on_gait), 10)
        self.diag_ros = DiagnosticsPublisher(self.ros_diag_pub, "mpc_node", self._status)
        self.stamped_cmd, self.stamped_posture = StampedCommands(), StampedCommands()
        self.gate = CommandWaitGate(period, p.scripted_commands, p.scripted_wait_timeout, self._covered,
                                    newest_due=p.sync == "realtime")
        self.posture_refused = 0
        # transient local: a volatile publisher does not connect; say so instead of dropping it silently
        for msg_type, topic, callback in ((TwistStamped, "/cmd_vel_stamped", self.on_cmd_stamped),
                                          (Vector3Stamped, "/posture_cmd_stamped", self.on_posture_stamped)):
            events = SubscriptionEventCallbacks(incompatible_qos=self._incompatible_qos(topic),
                                                use_default_callbacks=False)
            self.create_subscription(msg_type, topic, guard(topic, callback), SCRIPTED_COMMAND_QOS,
                                     event_callbacks=events)
        self.create_timer(0.02, self.on_wait_timer, clock=WALL_CLOCK)

    def _incompatible_qos(self, topic: str):
        def warn(_event) -> None:
            self.get_logger().error(
                f"a publisher on {topic} has an incompatible QoS and is not connected: publish it reliable "
                "and transient local (depth >= the samples ahead of /clock)", throttle_duration_sec=5.0)
        return warn

    def on_cmd_stamped(self, msg: TwistStamped) -> None:
        tw = msg.twist
        self._add_stamped(self.stamped_cmd, "/cmd_vel_stamped", msg.header.stamp,
                          (tw.linear.x, tw.linear.y, tw.angular.z))

    def on_posture_stamped(self, msg: Vector3Stamped) -> None:
        self._add_stamped(self.stamped_posture, "/posture_cmd_stamped", msg.header.stamp,
                          (msg.vector.x, msg.vector.y))

    def _add_stamped(self, buffer: StampedCommands, topic: str, stamp, values: tuple[float, ...]) -> None:
        k = stamp_tick(stamp.sec, stamp.nanosec, "header.stamp")
        if self.refusals.refused(k, topic):
            return
        # the stamp's tick * 1e-3: the same float as the MPC's t
        if not buffer.add(tick_to_seconds(k), values, self.t_now):
            cause = "non_finite" if not all(map(math.isfinite, values)) else "stamp_range"
            self.refusals.refuse(topic, Refusal(cause, f"non-finite, or stamped more than {buffer.max_lead} "
                                                "s ahead"))
        self._resume_if_covered()

    def _covered(self, tick: int) -> bool:
        """Have the stamped commands and postures of MPC tick `tick` arrived?"""
        t = tick_to_seconds(tick)
        return self.stamped_cmd.covers(t) and self.stamped_posture.covers(t)

    def _resume_if_covered(self) -> None:
        held = self.gate.commands_arrived()
        if held is not None:
            self.on_state(held.payload)

    def on_wait_timer(self) -> None:
        held = self.gate.poll(time.monotonic())  # tick 0 also waits for discovery: up to 10x longer
        if held is not None:
            self.get_logger().warn(f"no stamped command covering tick {held.tick}: planning "
                                   "without it", throttle_duration_sec=2.0)
            self.on_state(held.payload, waited=True)
        self.diag_ros.heartbeat()

    def _apply_stamped(self, t: float) -> None:
        """Every stamped command and posture <= t (s), oldest first, as if each arrived at its stamp."""
        for stamp, (vx, vy, wz) in self.stamped_cmd.pop_due(t):
            self.cmd.receive(stamp, vx, vy, wz)
        for _stamp, (roll, pitch) in self.stamped_posture.pop_due(t):
            self._set_posture(roll, pitch)

    def on_cmd(self, msg: Twist) -> None:
        if not self.cmd.receive(self.t_now, msg.linear.x, msg.linear.y, msg.angular.z):
            self.refusals.refuse("/cmd_vel", Refusal("non_finite", "keeping the last good command"))

    def on_posture(self, msg: Vector3) -> None:
        self._set_posture(msg.x, msg.y, "/posture_cmd")

    def _set_posture(self, roll: float, pitch: float, topic: str = "/posture_cmd_stamped") -> None:
        limit = self.cmd_cfg.max_posture
        finite = math.isfinite(roll) and math.isfinite(pitch)
        if not finite or max(abs(roll), abs(pitch)) > limit:
            self.posture_refused += 1
            self.refusals.refuse(topic, Refusal(
                "magnitude" if finite else "non_finite",
                f"posture ({roll:.3g}, {pitch:.3g}) rad: must be finite and within {limit} rad"))
            return
        self.posture = np.array([roll, pitch])

    def on_gait(self, msg: String) -> None:
        gait = text(msg.data, BOUNDS.max_text, "data", GAITS)
        if not self.refusals.refused(gait, "/gait_cmd"):
            self.planner.request_gait(gait, self.t_now)

    def on_raw_state(self, data: bytes) -> None:
        stamp = cdr_stamp(data, "header")
        if self.refusals.refused(stamp, STATE_TOPIC):
            return
        tick = stamp_tick(*stamp, "header.stamp", self.gate.last_tick, BOUNDS.max_tick_lead)
        if self.refusals.refused(tick, STATE_TOPIC):
            return
        self.t_now = tick_to_seconds(tick)
        self.diag_ros.on_tick(tick)
        if not self.gate.is_planning_tick(tick):
            return
        read = estimate_of_cdr(data, self.known_names, latest=self.gate.last_tick)
        if self.refusals.refused(read, STATE_TOPIC):
            return
        est, fields = read
        if not self.refusals.refused(verify_fields(self.auth, fields), STATE_TOPIC):
            self.on_state(est)

    def on_state(self, est: BodyEstimate, waited: bool = False) -> None:
        tick = est.tick
        self.t_now = tick_to_seconds(tick)
        verdict = self.gate.offer_state(tick, est, time.monotonic(), wait=not waited)
        if verdict is Verdict.REPEAT:  # a re-published tick: publish the same answer again
            self.gs_pub.publish(self.gs)
            self.fw_pub.publish(self.fw)
            return
        if verdict is not Verdict.ANSWER:  # not an MPC tick, or waiting for its stamped commands
            return
        self._apply_stamped(self.t_now)
        cmd = self.cmd.update(self.t_now)
        started = time.monotonic()
        if self.compensate:
            self.rate.add(tick, started)
            self.delay_s = round(self.delay.expected, 3)  # whole ticks: the plan's tick is t + d
            wrenches, contact = self.applied if self.applied is not None else (None, np.zeros(2, bool))
            est = predict_estimate(est, self.delay_s, wrenches, contact, self.cfg.mpc.mass)
        plan = self.planner.update(self.t_now + self.delay_s, est, cmd, self.posture)
        res = self.planner.last_result
        assert res is not None  # set by every planner.update
        if not plan_is_finite(plan):  # never on the graph: the low level's plan wait times out instead
            self.refusals.refuse("/foot_wrenches", Refusal("non_finite",
                                                           f"plan of tick {tick} not published"))
            return
        plan_to_msgs(plan, self.cfg.mpc.model, self.fw, self.gs)
        sign(self.auth, "/gait_state", self.gs)
        sign(self.auth, "/foot_wrenches", self.fw)
        self.gs_pub.publish(self.gs)
        self.fw_pub.publish(self.fw)
        if self.compensate:  # this update's wall time in sim time: the next plan's expected delay
            self.delay.add((time.monotonic() - started) * self.rate.rate)
            self.applied = (plan.wrenches, plan.mpc_contact)
        self.diag_pub.publish(solve_diagnostics_msg(tick, self.cfg.mpc.model, res, self.diag, cmd,
                                                    self.delay_s))
        if res.success and self.planner.last_problem is not None and \
                self.path_pub.get_subscription_count() > 0:
            predicted = self.planner.mpc.predicted_states(self.planner.last_problem, res.inputs)
            self.path_pub.publish(predicted_path_msg(tick, predicted))
        self.updates += 1
        if not res.success:
            self.failures += 1
            self.get_logger().warn(
                f"MPC solve failed at tick {tick} ({res.status}): fallback wrench published",
                                   throttle_duration_sec=1.0)
        self.gate.answered(tick)

    def _status(self) -> Status:
        n = self.refusals.total
        level, message = level_of({"stamped command timeouts": self.gate.timeouts > 0,
                                   "inputs refused": n >= REFUSALS_ERROR},
                                  {"solver failures": self.failures > 0, "inputs refused": n > 0})
        return level, message, {
            "updates": self.updates, "failures": self.failures, "model": self.cfg.mpc.model,
            "gait": self.planner.gait.pattern.name, "cmd_refused": self.cmd.refused,
            "stamped_refused": self.stamped_cmd.refused + self.stamped_posture.refused,
            "scripted_timeouts": self.gate.timeouts, "posture_refused": self.posture_refused,
            "delay_compensation_ms": round(self.delay_s * 1e3, 3),
            **self.refusals.values()}


def main() -> None:
    rclpy.init()
    spin_node(MpcNode(), polled=CLOCK_POLLED)  # use_sim_time: /clock polled (biped_ros.spin)


if __name__ == "__main__":
    main()
