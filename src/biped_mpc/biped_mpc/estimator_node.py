"""estimator_node: /joint_states + /imu (+ contact timing from /gait_state) -> /state_estimate at 1 kHz.

Thin shell around biped_mpc.estimator.StateEstimator. In lockstep it processes tick k only when the joint
states and IMU of tick k have both arrived and the gait state it needs (the MPC tick before k) is there, so a
run is deterministic (biped_core.lockstep.EstimatorGate). It never reads /ground_truth/odom unless
`use_ground_truth` is true (debug only: the published estimate then says source "ground_truth").
"""

from __future__ import annotations

import time

import numpy as np
import rclpy
from biped_core.lockstep import EstimatorGate, EstimatorStep, RepeatTick
from biped_core.ticks import period_ticks, tick_to_seconds
from biped_ros.diagnostics import diagnostic_array
from biped_ros.node import CONTROL_QOS, NODE_OPTIONS, fast_publisher, fast_subscription, stream_qos
from biped_ros.params import declare_config
from biped_ros.spin import spin_node
from biped_ros.stamps import stamp_to_tick
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from biped_mpc.controller import estimator_contact
from biped_mpc.estimator import StateEstimator
from biped_mpc.kinematics import BipedKinematics
from biped_mpc.params import EstimatorNodeConfig
from biped_mpc.ros_io import estimate_to_msg, gait_timing_plan, ground_truth_estimate, imu_to_arrays
from biped_msgs.msg import BipedState, GaitState


class EstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__("estimator_node", **NODE_OPTIONS)
        p = declare_config(self, EstimatorNodeConfig)
        self.cfg = p.estimator
        self.use_gt = p.use_ground_truth
        self.gate = EstimatorGate(period_ticks(p.mpc_dt), p.sync == "lockstep", p.gait_wait_timeout,
                                  use_ground_truth=self.use_gt)
        self.kin = BipedKinematics()
        self.names = self.kin.joint_names
        self.est = StateEstimator(self.cfg, self.kin)
        self.gait_msg: GaitState | None = None
        self.plan = None
        self.msg = BipedState()
        self.pub = fast_publisher(self, BipedState, "/state_estimate", CONTROL_QOS)
        self.diag_pub = fast_publisher(self, DiagnosticArray, "/diagnostics", 10)
        fast_subscription(self, JointState, "/joint_states", self.on_joints, stream_qos(p.sync))
        fast_subscription(self, Imu, "/imu", self.on_imu, stream_qos(p.sync))
        fast_subscription(self, GaitState, "/gait_state", self.on_gait, CONTROL_QOS)
        if self.use_gt:
            self.get_logger().warn(
                "use_ground_truth is ON: the estimate is the simulator's ground truth (debug)")
            fast_subscription(self, Odometry, "/ground_truth/odom", self.on_gt, CONTROL_QOS)
        self.create_timer(0.05, self.on_timer)
        self.rejected = 0

    def on_joints(self, msg: JointState) -> None:
        if list(msg.name) != self.names:
            self.rejected += 1
            self.get_logger().error(f"/joint_states names {list(msg.name)} are not the model's {self.names}",
                                    throttle_duration_sec=5.0)
            return
        self.run(self.gate.offer_joints(stamp_to_tick(msg.header.stamp), msg, time.monotonic()))

    def on_imu(self, msg: Imu) -> None:
        self.run(self.gate.offer_imu(stamp_to_tick(msg.header.stamp), msg, time.monotonic()))

    def on_gt(self, msg: Odometry) -> None:
        self.run(self.gate.offer_ground_truth(stamp_to_tick(msg.header.stamp), msg, time.monotonic()))

    def on_gait(self, msg: GaitState) -> None:
        self.gait_msg = msg
        self.run(self.gate.offer_gait(int(msg.tick), time.monotonic()))

    def on_timer(self) -> None:
        self.run(self.gate.poll(time.monotonic()))  # a gait wait past gait_wait_timeout: estimate without it
        g = self.gate
        self.diag_pub.publish(diagnostic_array("estimator_node", max(g.last_tick, 0), g.timeouts == 0,
                                               "ok" if g.timeouts == 0 else "gait state timeouts",
                                               {"tick": g.last_tick, "gait_timeouts": g.timeouts,
                                                "rejected": self.rejected, "source": self.msg.source}))

    def run(self, steps: list[EstimatorStep]) -> None:
        """Do what the gate released: estimate a tick, or publish the last estimate again."""
        for step in steps:
            if isinstance(step, RepeatTick):
                self.pub.publish(self.msg)
            else:
                self.process(step.tick, step.joints, step.imu, step.ground_truth)

    def process(self, k: int, js: JointState, imu: Imu, gt: Odometry | None) -> None:
        if self.gait_msg is not None and (self.plan is None or self.plan.tick != self.gate.gait_tick):
            self.plan = gait_timing_plan(self.gait_msg)
        contact = estimator_contact(self.plan, tick_to_seconds(k))
        quat, gyro, accel = imu_to_arrays(imu)
        est = self.est.update(k, np.asarray(js.position), np.asarray(js.velocity), quat, gyro, accel, contact)
        if gt is not None:
            est = ground_truth_estimate(gt, est)
        if not est.is_finite():
            self.get_logger().error(f"non-finite estimate at tick {k}: resetting the filter")
            self.est.initialized = False
            return
        estimate_to_msg(est, self.msg, self.names)
        self.pub.publish(self.msg)
        self.gate.answered(k)


def main() -> None:
    rclpy.init()
    spin_node(EstimatorNode())


if __name__ == "__main__":
    main()
