"""estimator_node: /joint_states + /imu (+ contact timing from /gait_state) -> /state_estimate at 1 kHz, and
the estimates of the MPC's ticks again on /state_estimate/mpc_ticks (biped_core.lockstep.PlanningTicks): the
MPC takes those, so it wakes once per MPC period instead of at every tick.

Thin shell around biped_mpc.estimator.StateEstimator. In lockstep it processes tick k only when the joint
states and IMU of tick k have both arrived and the gait state it needs (the MPC tick before k) is there, so a
run is deterministic (biped_core.lockstep.EstimatorGate). With `foot_switches` (shared) it also waits for the
/foot_switches of tick k and passes them on in the estimate's foot_switch (the low level's late reach reads
them); the filter itself does not use them. It never reads /ground_truth/odom unless
`use_ground_truth` is true (debug only: the published estimate then says source "ground_truth").

Input checks (biped_mpc.inputs via ros_io): a /joint_states, /imu, /gait_state or /ground_truth/odom that
fails them (names, lengths, non-finite or implausible values, stamps out of range or more than
max_tick_lead ahead) is dropped before it reaches the gate, counted per topic and cause in /diagnostics and
logged (biped_ros.refusals): the last valid data stay; a tick whose own sensor data were refused is left to
the sim's lockstep timeout (it then publishes the next tick), one whose gait state was refused to
gait_wait_timeout. A non-finite estimate is never published.

In a controller_container (biped_mpc.container) with the low level, each estimate is handed to it in the
process first (`local_readers`: the BodyEstimate itself, what the plain loop hands over), and only then
converted, signed and published to DDS for every other reader: intra-process delivery, as rclcpp's, so the
low level's command goes out before the estimate's own publishing.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import rclpy
from biped_core.authority import Authority
from biped_core.cdr import known_names, read_foot_switches, read_imu, read_joint_state
from biped_core.lockstep import EstimatorGate, EstimatorStep, PlanningTicks, RepeatTick
from biped_core.ticks import period_ticks, tick_to_seconds
from biped_core.validate import Refusal, bools, stamp_tick
from biped_ros.authority import verify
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
from biped_ros.spin import CLOCK_POLLED, spin_node, take_now
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from biped_mpc.controller import estimator_contact
from biped_mpc.controller_cdr import BipedStateCdr
from biped_mpc.estimator import StateEstimator
from biped_mpc.inputs import BOUNDS, GaitHalf, check_imu, check_joint_states, plan_of
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.params import EstimatorNodeConfig
from biped_mpc.ros_io import (
    estimate_to_cdr,
    gait_half,
    ground_truth_arrays,
    ground_truth_estimate,
)
from biped_mpc.state import BodyEstimate, Plan
from biped_msgs.msg import BipedState, FootSwitches, GaitState


class EstimatorNode(Node):
    def __init__(self, kinematics: BipedKinematics | None = None) -> None:
        """kinematics: the leg kinematics to use (a composed controller shares one: biped_mpc.container);
        None: its own."""
        super().__init__("estimator_node", **NODE_OPTIONS)
        p = declare_config(self, EstimatorNodeConfig)
        self.cfg = p.estimator
        self.use_gt = p.use_ground_truth
        self.gate = EstimatorGate(period_ticks(p.mpc_dt), p.sync == "lockstep", p.gait_wait_timeout,
                                  use_ground_truth=self.use_gt, use_foot_switches=p.foot_switches)
        self.kin = kinematics or BipedKinematics()
        self.names = self.kin.joint_names
        self.known_names = known_names(self.names)
        self.est = StateEstimator(self.cfg, self.kin)
        self.gait: GaitHalf | None = None  # the newest valid /gait_state
        self.plan: Plan | None = None
        # /state_estimate as CDR bytes laid out once (biped_mpc.controller_cdr); the last one, for repeats
        self.msg_cdr = BipedStateCdr(self.names)
        self.last_raw: bytes | None = None
        self.auth = Authority.from_env()  # the run MAC: /state_estimate signed, /gait_state checked
        self.pub = fast_publisher(self, BipedState, "/state_estimate", STREAM_PUBLISHER_QOS)
        self.planning = PlanningTicks(period_ticks(p.mpc_dt), newest_due=p.sync == "realtime")
        self.pub_mpc = fast_publisher(self, BipedState, "/state_estimate/mpc_ticks", CONTROL_QOS)
        self.diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        self.refusals = RefusalCounter(self.get_logger())
        subs = [(JointState, "/joint_states", self.on_joints), (Imu, "/imu", self.on_imu),
                (GaitState, "/gait_state", self.on_gait)]
        if self.use_gt:
            self.get_logger().warn(
                "use_ground_truth is ON: the estimate is the simulator's ground truth (debug)")
            subs.append((Odometry, "/ground_truth/odom", self.on_gt))
        if p.foot_switches:
            subs.append((FootSwitches, "/foot_switches", self.on_switches))
        by_topic = {}
        for msg_type, topic, callback in subs:  # realtime: the sensor streams keep only the newest sample
            sensor = topic in ("/joint_states", "/imu", "/foot_switches")
            qos = stream_qos(p.sync) if sensor else CONTROL_QOS
            # raw: the sensor streams are read from their bytes (biped_core.cdr), no Python message object
            by_topic[topic] = fast_subscription(self, msg_type, topic, self.refusals.guard(topic, callback),
                                                qos, raw=sensor)
        # realtime: the node wakes for /imu only, the last of the three sensor topics the sim publishes each
        # tick, and then takes the joint states and switches itself (biped_ros.spin self_taken): one wake-up
        # per tick instead of up to three. A sample that comes later waits for the next /imu, whose tick the
        # gate then estimates (realtime estimates the newest complete tick). Lockstep waits on all three.
        self.self_taken = frozenset({"/joint_states", "/foot_switches"} & set(by_topic)) \
            if p.sync == "realtime" else frozenset()
        self._taken_first = [by_topic[t] for t in ("/foot_switches", "/joint_states") if t in self.self_taken]
        self.diag = DiagnosticsPublisher(self.diag_pub, "estimator_node", self._status)
        self.create_timer(0.05, self.on_timer, clock=WALL_CLOCK)
        # in-process readers of /state_estimate (a composed low level): called with each estimate before it is
        # published to DDS (module docstring); `last` is the estimate published last (re-published ticks)
        self.local_readers: list[Callable[[BodyEstimate], None]] = []
        self.last: BodyEstimate | None = None

    def _stamp_tick(self, topic: str, sec: int, nanosec: int) -> int | None:
        """The checked tick of a header stamp (at most max_tick_lead past the last answered tick), or None
        (refused and counted)."""
        k = stamp_tick(sec, nanosec, "header.stamp", self.gate.last_tick, BOUNDS.max_tick_lead)
        return None if self.refusals.refused(k, topic) else k

    def on_joints(self, raw: bytes) -> None:
        f = read_joint_state(raw, self.known_names)
        if self.refusals.refused(f, "/joint_states"):
            return
        data = check_joint_states(f.names, f.position, f.velocity, self.names)
        k = self._stamp_tick("/joint_states", f.sec, f.nanosec)
        if k is not None and not self.refusals.refused(data, "/joint_states"):
            self.run(self.gate.offer_joints(k, data, time.monotonic()))

    def on_imu(self, raw: bytes) -> None:
        for sub in self._taken_first:  # realtime: the tick's joint states and switches, taken now
            take_now(sub, self)
        f = read_imu(raw)
        if self.refusals.refused(f, "/imu"):
            return
        data = check_imu(f.quat, f.gyro, f.accel)
        k = self._stamp_tick("/imu", f.sec, f.nanosec)
        if k is not None and not self.refusals.refused(data, "/imu"):
            self.run(self.gate.offer_imu(k, data, time.monotonic()))

    def on_switches(self, raw: bytes) -> None:
        f = read_foot_switches(raw)
        if self.refusals.refused(f, "/foot_switches"):
            return
        pressed = bools(f.pressed, 2, "pressed")
        k = self._stamp_tick("/foot_switches", f.sec, f.nanosec)
        if k is not None and not self.refusals.refused(pressed, "/foot_switches"):
            self.run(self.gate.offer_foot_switches(k, pressed, time.monotonic()))

    def on_gt(self, msg: Odometry) -> None:
        data = ground_truth_arrays(msg)
        k = self._stamp_tick("/ground_truth/odom", msg.header.stamp.sec, msg.header.stamp.nanosec)
        if k is not None and not self.refusals.refused(data, "/ground_truth/odom"):
            self.run(self.gate.offer_ground_truth(k, data, time.monotonic()))

    def on_gait(self, msg: GaitState) -> None:
        half = gait_half(msg, latest=max(self.gate.last_tick, self.gate.gait_tick))
        if self.refusals.refused(half, "/gait_state") or \
                self.refusals.refused(verify(self.auth, "/gait_state", msg), "/gait_state"):
            return
        self.gait = half
        self.run(self.gate.offer_gait(half.tick, time.monotonic()))

    def on_timer(self) -> None:
        self.run(self.gate.poll(time.monotonic()))  # a gait wait past gait_wait_timeout: estimate without it
        self.diag.heartbeat()

    def _status(self) -> Status:
        g, n = self.gate, self.refusals.total
        level, message = level_of({"gait state timeouts": g.timeouts > 0,
                                   "inputs refused": n >= REFUSALS_ERROR},
                                  {"inputs refused": n > 0})
        return level, message, {"tick": g.last_tick, "gait_timeouts": g.timeouts, "rejected": n,
                                "source": self.last.source if self.last is not None else "",
                                **self.refusals.values()}

    def run(self, steps: list[EstimatorStep]) -> None:
        """Do what the gate released: estimate a tick, or publish the last estimate again."""
        for step in steps:
            if isinstance(step, RepeatTick):
                if self.last is not None:
                    for reader in self.local_readers:
                        reader(self.last)
                if self.last_raw is not None:
                    self.pub.publish(self.last_raw)
                    if self.planning.take(step.tick):
                        self.pub_mpc.publish(self.last_raw)
            else:
                self.process(step.tick, step.joints, step.imu, step.ground_truth, step.foot_switches)

    def process(self, k: int, js: tuple[np.ndarray, np.ndarray], imu: tuple[np.ndarray, ...],
                gt: tuple[np.ndarray, ...] | None, switches: np.ndarray | None = None) -> None:
        """Estimate tick k from checked joint states (q, dq), IMU (quat, gyro, accel) and ground truth; the
        foot switches (2,) bool passed on (None: none)."""
        if self.gait is not None and (self.plan is None or self.plan.tick != self.gate.gait_tick):
            self.plan = plan_of(None, self.gait)
        contact = estimator_contact(self.plan, tick_to_seconds(k))
        quat, gyro, accel = imu
        est = self.est.update(k, js[0], js[1], quat, gyro, accel, contact)
        est.foot_switch = switches
        if gt is not None:
            est = ground_truth_estimate(gt, est)
        if not est.is_finite():
            self.refusals.refuse("/state_estimate", Refusal("non_finite", f"estimate of tick {k}"))
            self.get_logger().error(f"non-finite estimate at tick {k}: resetting the filter")
            self.est.initialized = False
            return
        self.last = est
        for reader in self.local_readers:  # a composed low level answers before the DDS publish
            reader(est)
        self.last_raw = estimate_to_cdr(est, self.msg_cdr, self.auth)
        self.pub.publish(self.last_raw)
        if self.planning.take(k):
            self.pub_mpc.publish(self.last_raw)  # the same bytes, the same MAC (it covers the content only)
        self.gate.answered(k)
        self.diag.on_tick(k)


def main() -> None:
    rclpy.init()
    node = EstimatorNode()
    # use_sim_time: /clock polled; realtime: joint states and switches taken at each /imu (biped_ros.spin)
    spin_node(node, polled=CLOCK_POLLED, self_taken=node.self_taken)


if __name__ == "__main__":
    main()
