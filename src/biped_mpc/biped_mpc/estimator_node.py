"""estimator_node: /joint_states + /imu (+ contact timing from /gait_state) -> /state_estimate at 1 kHz.

Thin shell around biped_mpc.estimator.StateEstimator. In lockstep it processes tick k only when the joint
states and IMU of tick k have both arrived and the gait state it needs (the MPC tick before k) is there, so a
run is deterministic. It never reads /ground_truth/odom unless `use_ground_truth` is true (debug only: the
published estimate then says source "ground_truth").
"""

from __future__ import annotations

import time

import numpy as np
import rclpy
from biped_core.ticks import period_ticks, tick_to_seconds
from biped_ros.diagnostics import diagnostic_array
from biped_ros.node import CONTROL_QOS, NODE_OPTIONS, fast_publisher, fast_subscription
from biped_ros.spin import spin_node
from biped_ros.stamps import stamp_to_tick
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from biped_mpc.controller import estimator_contact
from biped_mpc.estimator import StateEstimator
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.params import estimator_config
from biped_mpc.ros_io import declare, estimate_to_msg, msgs_to_plan
from biped_mpc.state import BodyEstimate, quat_to_rot
from biped_msgs.msg import BipedState, FootWrenches, GaitState


class EstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__("estimator_node", **NODE_OPTIONS)
        self.cfg = estimator_config(lambda name, default, desc: declare(self, name, default, desc))
        self.lockstep = declare(self, "sync", "lockstep", "lockstep | realtime") == "lockstep"
        self.use_gt = declare(self, "use_ground_truth", False, "DEBUG ONLY: publish ground truth as estimate")
        self.period = period_ticks(declare(self, "mpc_dt", 0.03, "s, MPC period"))
        self.gait_wait = declare(self, "gait_wait_timeout", 0.5, "s wall, longest wait for /gait_state")
        self.kin = BipedKinematics()
        self.names = self.kin.joint_names
        self.est = StateEstimator(self.cfg, self.kin)
        self.joint_buf: dict[int, JointState] = {}
        self.imu_buf: dict[int, Imu] = {}
        self.gt_buf: dict[int, Odometry] = {}
        self.plans: dict[int, object] = {}
        self.gait_msg: GaitState | None = None
        self.gait_tick = -1
        self.plan = None
        self.waiting_since: float | None = None
        self.gait_timeouts = 0
        self.gave_up_need = -1  # MPC tick whose gait state timed out (waited for once only)
        self.msg = BipedState()
        self.pub = fast_publisher(self, BipedState, "/state_estimate", CONTROL_QOS)
        self.diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        fast_subscription(self, JointState, "/joint_states", self.on_joints, CONTROL_QOS)
        fast_subscription(self, Imu, "/imu", self.on_imu, CONTROL_QOS)
        fast_subscription(self, GaitState, "/gait_state", self.on_gait, CONTROL_QOS)
        if self.use_gt:
            self.get_logger().warn(
                "use_ground_truth is ON: the estimate is the simulator's ground truth (debug)")
            fast_subscription(self, Odometry, "/ground_truth/odom", self.on_gt, CONTROL_QOS)
        self.create_timer(0.05, self.on_timer)
        self.last_tick = -1
        self.rejected = 0

    def on_joints(self, msg: JointState) -> None:
        if list(msg.name) != self.names:
            self.rejected += 1
            self.get_logger().error(f"/joint_states names {list(msg.name)} are not the model's {self.names}",
                                    throttle_duration_sec=5.0)
            return
        self.joint_buf[stamp_to_tick(msg.header.stamp)] = msg
        self.try_process()

    def on_imu(self, msg: Imu) -> None:
        self.imu_buf[stamp_to_tick(msg.header.stamp)] = msg
        self.try_process()

    def on_gt(self, msg: Odometry) -> None:
        self.gt_buf[stamp_to_tick(msg.header.stamp)] = msg
        self.try_process()

    def on_gait(self, msg: GaitState) -> None:
        self.gait_msg = msg
        self.gait_tick = int(msg.tick)
        self.try_process()

    def on_timer(self) -> None:
        if self.waiting_since is not None and time.monotonic() - self.waiting_since > self.gait_wait:
            self.gait_timeouts += 1
            self.try_process(force=True)
        ok = self.gait_timeouts == 0
        self.diag_pub.publish(diagnostic_array("estimator_node", max(self.last_tick, 0), ok,
                                               "ok" if self.gait_timeouts == 0 else "gait state timeouts",
                                               {"tick": self.last_tick, "gait_timeouts": self.gait_timeouts,
                                                "rejected": self.rejected, "source": self.msg.source}))

    def try_process(self, force: bool = False) -> None:
        while True:
            ticks = sorted(set(self.joint_buf) & set(self.imu_buf))
            if self.use_gt:
                ticks = [k for k in ticks if k in self.gt_buf]
            if not ticks:
                return
            k = ticks[0]
            if k <= self.last_tick:  # a re-published tick (sim waiting for discovery): answer it again
                if k == self.last_tick:
                    self.pub.publish(self.msg)
                self.joint_buf.pop(k, None)
                self.imu_buf.pop(k, None)
                self.gt_buf.pop(k, None)
                continue
            need = self.period * ((k - 1) // self.period) if k >= 1 else -1
            missing = need >= 0 and self.gait_tick < need and need != self.gave_up_need
            if self.lockstep and missing and not force:
                if self.waiting_since is None:
                    self.waiting_since = time.monotonic()
                return
            if force:  # the plan of this period never came: do not wait for it again on its other ticks
                self.gave_up_need = need
            force = False
            self.waiting_since = None
            self.process(k, self.joint_buf.pop(k), self.imu_buf.pop(k), self.gt_buf.pop(k, None))
            for buf in (self.joint_buf, self.imu_buf, self.gt_buf):
                for old in [t for t in buf if t < k]:
                    del buf[old]

    def process(self, k: int, js: JointState, imu: Imu, gt: Odometry | None) -> None:
        if self.gait_msg is not None and (self.plan is None or self.plan.tick != self.gait_tick):
            self.plan = _timing_only_plan(self.gait_msg)
        contact = estimator_contact(self.plan, tick_to_seconds(k))
        o, w, a = imu.orientation, imu.angular_velocity, imu.linear_acceleration
        quat = np.array([o.w, o.x, o.y, o.z])
        est = self.est.update(k, np.asarray(js.position), np.asarray(js.velocity), quat,
                              np.array([w.x, w.y, w.z]), np.array([a.x, a.y, a.z]), contact)
        if gt is not None:
            p, q, v, av = gt.pose.pose.position, gt.pose.pose.orientation, gt.twist.twist.linear, \
                gt.twist.twist.angular
            gq = np.array([q.w, q.x, q.y, q.z])
            est = BodyEstimate(k, np.array([p.x, p.y, p.z]), gq, np.array([v.x, v.y, v.z]),
                               quat_to_rot(gq) @ np.array([av.x, av.y, av.z]), est.q, est.dq,
                               est.foot_contact,
                               "ground_truth")
        if not est.is_finite():
            self.get_logger().error(f"non-finite estimate at tick {k}: resetting the filter")
            self.est.initialized = False
            return
        estimate_to_msg(est, self.msg, self.names)
        self.pub.publish(self.msg)
        self.last_tick = k


def _timing_only_plan(gs: GaitState):
    """A Plan carrying only the swing timing of a GaitState (all the estimator needs)."""
    fw = FootWrenches()
    fw.tick = gs.tick
    return msgs_to_plan(fw, gs)


def main() -> None:
    rclpy.init()
    spin_node(EstimatorNode())


if __name__ == "__main__":
    main()
