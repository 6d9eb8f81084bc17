"""ROS adapters of the controller nodes: message <-> numpy conversions and QoS (a shell module: it imports
message packages, the cores never do)."""

from __future__ import annotations

import array
import struct

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from biped_mpc.state import BodyEstimate, Plan
from biped_msgs.msg import BipedState, FootWrenches, GaitState, JointCommand

CONTROL_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
LEGS = ("left", "right")


def tick_to_stamp(tick: int, stamp: Time | None = None) -> Time:
    """Header stamp of sim tick `tick` (1 ms)."""
    stamp = stamp or Time()
    stamp.sec = int(tick // 1000)
    stamp.nanosec = int(tick % 1000) * 1_000_000
    return stamp


def stamp_to_tick(stamp: Time) -> int:
    return int(stamp.sec) * 1000 + int(stamp.nanosec) // 1_000_000


def raw_header_tick(data: bytes) -> int:
    """Tick of a serialized (CDR) message that starts with std_msgs/Header, without deserializing it:
    after the 4-byte encapsulation header come int32 sec and uint32 nanosec of the stamp."""
    sec, nanosec = (_STAMP_LE if data[1] & 1 else _STAMP_BE).unpack_from(data, 4)  # odd kind: little endian
    return sec * 1000 + nanosec // 1_000_000


_STAMP_LE, _STAMP_BE = struct.Struct("<iI"), struct.Struct(">iI")


def _f64(a: np.ndarray) -> array.array:
    """A float64[] field value: array.array("d") from the numpy buffer (the same doubles, bit for bit; rclpy
    copies an array.array with one memcpy instead of converting a list element by element)."""
    return array.array("d", np.ascontiguousarray(a, dtype=np.float64).tobytes())


def estimate_to_msg(est: BodyEstimate, msg: BipedState, names: list[str]) -> BipedState:
    msg.header.frame_id = "world"
    tick_to_stamp(est.tick, msg.header.stamp)
    msg.tick = int(est.tick)
    msg.source = est.source
    p = msg.pose.position
    p.x, p.y, p.z = (float(v) for v in est.position)
    o = msg.pose.orientation
    o.w, o.x, o.y, o.z = (float(v) for v in est.quat)
    lv, av = msg.linear_velocity, msg.angular_velocity
    lv.x, lv.y, lv.z = (float(v) for v in est.linear_velocity)
    av.x, av.y, av.z = (float(v) for v in est.angular_velocity)
    if msg.name is not names:  # the same list every tick: assigned once
        msg.name = names
    msg.position = _f64(est.q)
    msg.velocity = _f64(est.dq)
    msg.foot_contact = [bool(c) for c in est.foot_contact]
    return msg


def msg_to_estimate(msg: BipedState) -> BodyEstimate:
    p, o = msg.pose.position, msg.pose.orientation
    lv, av = msg.linear_velocity, msg.angular_velocity
    return BodyEstimate(int(msg.tick), np.array([p.x, p.y, p.z]), np.array([o.w, o.x, o.y, o.z]),
                        np.array([lv.x, lv.y, lv.z]), np.array([av.x, av.y, av.z]),
                        np.asarray(msg.position, float), np.asarray(msg.velocity, float),
                        np.asarray(msg.foot_contact, bool), msg.source)


def plan_to_msgs(plan: Plan, model: int, fw: FootWrenches, gs: GaitState) -> tuple[FootWrenches, GaitState]:
    for msg in (fw, gs):
        tick_to_stamp(plan.tick, msg.header.stamp)
        msg.header.frame_id = "world"
        msg.tick = int(plan.tick)
    fw.model = int(model)
    fw.valid = bool(plan.valid)
    for i, foot in enumerate(fw.feet):
        w = plan.wrenches[i]
        foot.name = LEGS[i]
        foot.in_contact = bool(plan.mpc_contact[i])
        foot.force.x, foot.force.y, foot.force.z = (float(v) for v in w[:3])
        foot.moment.x, foot.moment.y, foot.moment.z = (float(v) for v in w[3:])
        yaw = float(plan.touchdown_yaw[i]) if not plan.mpc_contact[i] else float(plan.foot_yaw[i])
        c, s = np.cos(yaw), np.sin(yaw)
        foot.moment_y = float(-s * w[3] + c * w[4])
        foot.moment_z = float(w[5])
        foot.foot_yaw = yaw
    gs.gait = plan.gait
    gs.cycle_time = float(plan.cycle_time)
    gs.phase = float(plan.phase)
    t = plan.tick * 1e-3
    gs.contact = [bool(not s) for s in plan.in_swing(t)]
    gs.swing_phase = [float(v) for v in plan.swing_phase(t)]
    gs.horizon_contact = plan.horizon_contact.astype(np.uint8).reshape(-1).tolist()
    for i in range(2):
        gs.touchdown[i].x, gs.touchdown[i].y, gs.touchdown[i].z = (float(v) for v in plan.touchdown[i])
    gs.touchdown_yaw = [float(v) for v in plan.touchdown_yaw]
    gs.swing_start = [float(v) for v in plan.swing_start]
    gs.swing_duration = [float(v) for v in plan.swing_duration]
    gs.apex_height = float(plan.apex_height)
    return fw, gs


def msgs_to_plan(fw: FootWrenches, gs: GaitState) -> Plan:
    wrenches = np.array([[f.force.x, f.force.y, f.force.z, f.moment.x, f.moment.y, f.moment.z]
                         for f in fw.feet])
    contact = np.asarray(gs.horizon_contact, bool).reshape(-1, 2)
    return Plan(tick=int(fw.tick), wrenches=wrenches, mpc_contact=np.array([f.in_contact for f in fw.feet]),
                valid=bool(fw.valid), gait=gs.gait, phase=float(gs.phase),
                swing_start=np.asarray(gs.swing_start, float),
                swing_duration=np.asarray(gs.swing_duration, float),
                touchdown=np.array([[p.x, p.y, p.z] for p in gs.touchdown]),
                touchdown_yaw=np.asarray(gs.touchdown_yaw, float), apex_height=float(gs.apex_height),
                horizon_contact=contact, cycle_time=float(gs.cycle_time),
                foot_yaw=np.array([f.foot_yaw for f in fw.feet]))


def command_msg(tick: int, names: list[str], tau: np.ndarray, mode: int, msg: JointCommand) -> JointCommand:
    tick_to_stamp(tick, msg.header.stamp)
    msg.tick = int(tick)
    if msg.name is not names:
        msg.name = names
    msg.effort = _f64(tau)
    msg.mode = int(mode)
    return msg


def declare(node, name: str, default, description: str):
    """Declare a parameter with a description and return its value."""
    from rcl_interfaces.msg import ParameterDescriptor

    return node.declare_parameter(name, default, ParameterDescriptor(description=description)).value


def diagnostic_array(node_name: str, stamp_tick: int, level_ok: bool, message: str, values: dict):
    """A DiagnosticArray with one status of `values` (stringified)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    arr = DiagnosticArray()
    tick_to_stamp(stamp_tick, arr.header.stamp)
    st = DiagnosticStatus()
    st.name = node_name
    st.hardware_id = "biped"
    st.level = DiagnosticStatus.OK if level_ok else DiagnosticStatus.WARN
    st.message = message
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    arr.status = [st]
    return arr


def spin(node) -> None:
    """Spin one node: the lean loop of biped_sim.ros_io.spin (same callbacks, far less executor overhead per
    callback), or `rclpy.spin` when the environment has BIPED_SPIN=rclpy (comparison, fallback)."""
    from biped_sim.ros_io import spin as lean_spin

    lean_spin(node)


def spin_node(node) -> None:
    """main() body per STYLE.md: spin until Ctrl-C or external shutdown, then clean up."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def fast_subscription(node, msg_type, topic: str, callback, qos):
    """A subscription without the default QoS-event handlers: each one is an extra wait-set entity that the
    rclpy executor rebuilds on every spin, which is what limits a 1 kHz Python loop."""
    from rclpy.event_handler import SubscriptionEventCallbacks

    return node.create_subscription(msg_type, topic, callback, qos,
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))


def fast_publisher(node, msg_type, topic: str, qos):
    """A publisher without the default QoS-event handlers (see fast_subscription)."""
    from rclpy.event_handler import PublisherEventCallbacks

    return node.create_publisher(msg_type, topic, qos,
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


# The 1 kHz nodes run without the six parameter services: they would add six entities to every executor spin.
# Parameters are still set at start-up (--ros-args -p / --params-file); they cannot be changed at run time.
NODE_OPTIONS = {"start_parameter_services": False}
