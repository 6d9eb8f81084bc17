"""biped_sim.state_cdr against rclpy: each encoder's bytes deserialize (`rclpy.serialization`) to the message
built field by field (what sim_node published before it sent bytes), every float bit for bit, on random
values, over several ticks of one encoder (its buffer is rewritten in place). (Not byte for byte against
`serialize_message`: Fast CDR leaves alignment padding uninitialised, and its buffer can be longer.)"""

from __future__ import annotations

import array

import numpy as np
from biped_core.cdr_write import TfMessageCdr
from biped_sim.state_cdr import ClockCdr, FootContactsCdr, FootSwitchesCdr, ImuCdr, JointStateCdr, OdometryCdr
from geometry_msgs.msg import TransformStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from tf2_msgs.msg import TFMessage

from biped_msgs.msg import FootContacts, FootSwitches

doubles = st.floats(allow_nan=False, width=64)
stamps = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))
text = st.text(max_size=12).filter(lambda s: "\x00" not in s)


def same(raw: bytes, m) -> bool:
    """`raw` deserializes to a message equal to `m`, and both serialize to the same length; floats bit for
    bit (== would take -0.0 for 0.0): compared through rclpy's serialization of each, padding masked."""
    got = deserialize_message(raw, type(m))
    if got != m:
        return False
    a, b = serialize_message(got), serialize_message(m)
    return len(a) == len(b) and _floats(got) == _floats(m)


def _floats(m) -> list[bytes]:
    """Every float64 of `m` (recursively) as its 8 bytes."""
    out: list[bytes] = []
    for name in m.get_fields_and_field_types():
        v = getattr(m, name)
        if isinstance(v, float):
            out.append(np.float64(v).tobytes())
        elif isinstance(v, (array.array, np.ndarray)) and np.asarray(v).dtype == np.float64:
            out.append(np.asarray(v).tobytes())
        elif hasattr(v, "get_fields_and_field_types"):
            out += _floats(v)
        elif isinstance(v, list) and v and hasattr(v[0], "get_fields_and_field_types"):
            for x in v:
                out += _floats(x)
    return out


def vec(n: int):
    return st.lists(doubles, min_size=n, max_size=n).map(np.array)


def ticks(element):
    """Three successive ticks' values for one encoder."""
    return st.lists(st.tuples(stamps, element), min_size=3, max_size=3)


@settings(max_examples=60)
@given(st.lists(text, min_size=0, max_size=12), text, st.data())
def test_joint_state(names, frame_id, data) -> None:
    n = len(names)
    enc = JointStateCdr(names, frame_id)
    for (sec, nsec), (q, dq, tau) in data.draw(ticks(st.tuples(vec(n), vec(n), vec(n)))):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.header.frame_id = frame_id
        m.name = names
        m.position, m.velocity, m.effort = (array.array("d", v.tobytes()) for v in (q, dq, tau))
        assert same(enc.encode(sec, nsec, q, dq, tau), m)


@settings(max_examples=60)
@given(text, ticks(st.tuples(vec(4), vec(3), vec(3))))
def test_imu(frame_id, values) -> None:
    enc = ImuCdr(frame_id)
    for (sec, nsec), (quat, gyro, accel) in values:
        m = Imu()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.header.frame_id = frame_id
        o = m.orientation
        o.w, o.x, o.y, o.z = quat.tolist()
        g = m.angular_velocity
        g.x, g.y, g.z = gyro.tolist()
        a = m.linear_acceleration
        a.x, a.y, a.z = accel.tolist()
        assert same(enc.encode(sec, nsec, quat, gyro, accel), m)


@settings(max_examples=30)
@given(ticks(st.just(None)))
def test_clock(values) -> None:
    enc = ClockCdr()
    for (sec, nsec), _ in values:
        m = Clock()
        m.clock.sec, m.clock.nanosec = sec, nsec
        assert same(enc.encode(sec, nsec), m)


@settings(max_examples=60)
@given(text, text, ticks(st.tuples(vec(3), vec(4), vec(3), vec(3))))
def test_odometry(frame_id, child, values) -> None:
    enc = OdometryCdr(frame_id, child)
    for (sec, nsec), (pos, quat, lin, ang) in values:
        m = Odometry()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.header.frame_id, m.child_frame_id = frame_id, child
        p, q = m.pose.pose.position, m.pose.pose.orientation
        p.x, p.y, p.z = pos.tolist()
        q.w, q.x, q.y, q.z = quat.tolist()
        lv, av = m.twist.twist.linear, m.twist.twist.angular
        lv.x, lv.y, lv.z = lin.tolist()
        av.x, av.y, av.z = ang.tolist()
        assert same(enc.encode(sec, nsec, pos, quat, lin, ang), m)


@settings(max_examples=60)
@given(doubles, ticks(st.tuples(st.integers(0, 2**64 - 1), vec(6), st.lists(st.booleans(), min_size=2,
                                                                                max_size=2))))
def test_foot_contacts(threshold, values) -> None:
    enc = FootContactsCdr(threshold)
    for (sec, nsec), (tick, forces, contact) in values:
        m = FootContacts()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.tick = tick
        m.contact_threshold = threshold
        f = forces.reshape(2, 3)
        for i in range(2):
            v = m.force[i]
            v.x, v.y, v.z = f[i].tolist()
        m.in_contact = contact
        assert same(enc.encode(sec, nsec, tick, f, np.array(contact)), m)


@settings(max_examples=40)
@given(text, doubles, ticks(st.lists(st.booleans(), min_size=2, max_size=2)))
def test_foot_switches(frame_id, threshold, values) -> None:
    enc = FootSwitchesCdr(frame_id, threshold)
    for (sec, nsec), pressed in values:
        m = FootSwitches()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.header.frame_id = frame_id
        m.threshold = threshold
        m.pressed = pressed
        assert same(enc.encode(sec, nsec, np.array(pressed)), m)


@settings(max_examples=40)
@given(st.lists(st.tuples(text, text), min_size=0, max_size=12), st.data())
def test_tf_message(frames, data) -> None:
    n = len(frames)
    enc = TfMessageCdr(frames)
    for (sec, nsec), (xyz, quat) in data.draw(ticks(st.tuples(vec(3 * n), vec(4 * n)))):
        xyz, quat = xyz.reshape(n, 3), quat.reshape(n, 4)
        m = TFMessage()
        for (parent, child), p, q in zip(frames, xyz, quat, strict=True):
            t = TransformStamped()
            t.header.stamp.sec, t.header.stamp.nanosec = sec, nsec
            t.header.frame_id, t.child_frame_id = parent, child
            tr, ro = t.transform.translation, t.transform.rotation
            tr.x, tr.y, tr.z = p.tolist()
            ro.w, ro.x, ro.y, ro.z = q.tolist()
            m.transforms.append(t)
        assert same(enc.encode(sec, nsec, xyz, quat), m)
