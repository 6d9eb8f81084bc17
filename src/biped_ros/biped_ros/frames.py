"""The robot model and its frames on the graph: /robot_description, /tf_static and /tf (the ROS shell of
``biped_sim.urdf``, which gives the URDF text and its ``KinematicTree``; what robot_state_publisher does
for a URDF, from the sim's own state).

- ``/robot_description`` (std_msgs/String): the URDF generated from the MJCF, latched (reliable, transient
  local, depth 1), published once at start-up;
- ``/tf_static`` (tf2_msgs/TFMessage, transient local, depth 1): every fixed joint of the URDF (the sites:
  ``imu``, the feet's sole/toe/heel points), stamped at tick 0;
- ``/tf`` (tf2_msgs/TFMessage, reliable, depth 100): ``odom -> base_link`` from the ground truth and every
  revolute joint's ``parent -> child`` from the joint angles, one message every ``period_ticks`` sim ticks,
  stamped with that tick (sim time, the stamp of the /joint_states of the same tick).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from biped_core.arrays import FloatArray
from biped_core.cdr_write import TfMessageCdr
from biped_core.ticks import tick_to_sec_nanosec
from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from biped_ros.node import fast_publisher
from biped_ros.stamps import tick_to_stamp

ODOM_FRAME: str = "odom"  # REP-105: world-fixed; the sim's world frame
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
TF_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)


def _transform(parent: str, child: str) -> TransformStamped:
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    return t


def _fill(t: TransformStamped, xyz: Any, quat_wxyz: Any) -> None:
    tr, ro = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z = float(xyz[0]), float(xyz[1]), float(xyz[2])
    ro.w, ro.x, ro.y, ro.z = (float(quat_wxyz[i]) for i in range(4))


class TfPublisher:
    """Publishes `urdf` and the frames of `tree` on `node`: a ``biped_sim.urdf.KinematicTree`` (``fixed``
    and ``revolute`` joints with parent, child, xyz, quat; ``root_link``; ``transforms(qpos)``)."""

    def __init__(self, node: Any, urdf: str, tree: Any, period_ticks: int) -> None:
        self.tree = tree
        self.period_ticks = period_ticks
        description = String()
        description.data = urdf
        fast_publisher(node, String, "/robot_description", LATCHED_QOS).publish(description)
        static = TFMessage()
        static.transforms = [self._static(j) for j in tree.fixed]
        fast_publisher(node, TFMessage, "/tf_static", LATCHED_QOS).publish(static)
        self.pub_tf = fast_publisher(node, TFMessage, "/tf", TF_QOS) if period_ticks > 0 else None
        # /tf as CDR bytes laid out once (biped_core.cdr_write): odom -> root link, then the revolute joints
        pairs = [(ODOM_FRAME, tree.root_link), *((j.parent, j.child) for j in tree.revolute)]
        self.tf_cdr = TfMessageCdr(pairs)

    @staticmethod
    def _static(j: Any) -> TransformStamped:
        t = _transform(j.parent, j.child)
        tick_to_stamp(0, t.header.stamp)
        _fill(t, j.xyz, j.quat)
        return t

    def maybe_publish(self, tick: int, base_pos: FloatArray, base_quat: FloatArray, qpos: FloatArray) -> bool:
        """At every `period_ticks`-th tick: /tf of that tick from the trunk pose (m, w x y z quaternion,
        odom frame) and MuJoCo's qpos (nq,). True if published."""
        if self.pub_tf is None or tick % self.period_ticks:
            return False
        xyz, quat = self.tree.transforms(qpos)
        sec, nanosec = tick_to_sec_nanosec(tick)
        self.pub_tf.publish(self.tf_cdr.encode(sec, nanosec, np.vstack((base_pos, xyz)),
                                               np.vstack((base_quat, quat))))
        return True

