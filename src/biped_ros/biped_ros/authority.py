"""The run MAC of the controlled messages (biped_core.authority) on the ROS side: the content each MAC
covers, ``sign`` for the publisher and ``verify`` for the subscriber.

Covered content: every field of the message but ``auth`` and ``header.frame_id``, packed by hand (a few us;
not the CDR: rclpy's serialize_message costs some 24 us, and its alignment padding is not zeroed, so the same
message does not always give the same bytes).
"""

from __future__ import annotations

import array
import struct
from typing import Any

import numpy as np
from biped_core.authority import Authority
from biped_core.cdr import BipedStateFields, JointCommandFields
from biped_core.validate import Refusal

_D = struct.Struct("<13d")


def _f64(values: Any) -> bytes:
    if isinstance(values, array.array) and values.typecode == "d":
        return values.tobytes()
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return np.ascontiguousarray(values).tobytes()
    return array.array("d", values).tobytes()


def _content(topic: str, msg: Any) -> bytes:
    st = msg.header.stamp
    head = struct.pack("<iI", st.sec, st.nanosec)
    if topic == "/joint_command":
        return command_content(st.sec, st.nanosec, msg.mode, msg.name, msg.effort)
    if topic == "/state_estimate":
        p, o = msg.pose.position, msg.pose.orientation
        lv, av = msg.linear_velocity, msg.angular_velocity
        return estimate_content(st.sec, st.nanosec, (p.x, p.y, p.z, o.w, o.x, o.y, o.z, lv.x, lv.y, lv.z,
                                                     av.x, av.y, av.z),
                                msg.foot_contact, msg.foot_switch, msg.source, msg.name, msg.position,
                                msg.velocity)
    if topic == "/foot_wrenches":
        parts = [head, bytes([msg.model, bool(msg.valid)])]
        for f in msg.feet:
            parts += [f.name.encode(), b"\0", bytes([bool(f.in_contact)]),
                      _f64([f.force.x, f.force.y, f.force.z, f.moment.x, f.moment.y, f.moment.z, f.moment_y,
                            f.moment_z, f.foot_yaw])]
        return b"".join(parts)
    if topic == "/gait_state":
        pts = [v for p in (*msg.liftoff, *msg.touchdown) for v in (p.x, p.y, p.z)]
        return b"".join((head, msg.gait.encode(), b"\0", bytes(bool(c) for c in msg.contact),
                         bytes(msg.horizon_contact),
                         _f64([msg.cycle_time, msg.phase, *msg.swing_phase, *pts, *msg.touchdown_yaw,
                               *msg.swing_start, *msg.swing_duration, msg.apex_height])))
    raise ValueError(f"no run MAC for topic {topic}")


def command_content(sec: int, nanosec: int, mode: int, names: Any, effort: Any) -> bytes:
    """The covered content of a /joint_command, from a message or from the values its CDR is written from."""
    return b"".join((struct.pack("<iI", sec, nanosec), bytes([mode]), "\0".join(names).encode(), b"\0",
                     _f64(effort)))


def estimate_content(sec: int, nanosec: int, numbers: Any, foot_contact: Any, foot_switch: Any, source: str,
                     names: Any, q: Any, dq: Any) -> bytes:
    """The covered content of a /state_estimate, from a message, from the fields biped_core.cdr read, or
    from the values its CDR is written from: numbers = position (3), quaternion w x y z (4), linear and
    angular velocity (3 + 3)."""
    return b"".join((struct.pack("<iI", sec, nanosec), _D.pack(*numbers),
                     bytes(bool(c) for c in foot_contact), bytes([len(foot_switch)]),
                     bytes(bool(c) for c in foot_switch), source.encode(), b"\0", "\0".join(names).encode(),
                     b"\0", _f64(q), _f64(dq)))


def verify_fields(auth: Authority, f: BipedStateFields) -> Refusal | None:
    """`verify` of a /state_estimate taken raw and read by biped_core.cdr.read_biped_state."""
    if not auth.enabled:
        return None
    numbers = (*f.position, *f.quat, *f.linear_velocity, *f.angular_velocity)
    return auth.check(f.auth, "/state_estimate", int(f.tick),
                      estimate_content(f.sec, f.nanosec, numbers, f.foot_contact, f.foot_switch, f.source,
                                        f.names, f.q, f.dq))


def verify_command_fields(auth: Authority, f: JointCommandFields) -> Refusal | None:
    """`verify` of a /joint_command taken raw and read by biped_core.cdr.read_joint_command."""
    if not auth.enabled:
        return None
    return auth.check(f.auth, "/joint_command", int(f.tick),
                      command_content(f.sec, f.nanosec, f.mode, f.names, f.effort))


def sign(auth: Authority, topic: str, msg: Any) -> Any:
    """Set ``msg.auth`` to the run MAC of ``msg`` on ``topic`` (nothing when signing is off); returns msg."""
    if auth.enabled:
        msg.auth = ""
        msg.auth = auth.mac(topic, int(msg.tick), _content(topic, msg))
    return msg


def verify(auth: Authority, topic: str, msg: Any) -> Refusal | None:
    """None if ``msg`` carries the run MAC of its content on ``topic`` (or checking is off), else the
    Refusal ("unsigned" or "forged")."""
    if not auth.enabled:
        return None
    return auth.check(msg.auth, topic, int(msg.tick), _content(topic, msg))
