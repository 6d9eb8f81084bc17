"""biped_core.cdr against rclpy's own serialization: random messages serialized by rclpy read back field for
field, bit for bit; every truncation and random byte string gives a cdr Refusal, never an exception."""

from __future__ import annotations

import array

import numpy as np
from biped_core.cdr import (
    known_names,
    read_biped_state,
    read_foot_switches,
    read_imu,
    read_joint_command,
    read_joint_state,
)
from biped_core.validate import Refusal
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState

from biped_msgs.msg import BipedState, FootSwitches, JointCommand

doubles = st.floats(allow_nan=True, allow_infinity=True, width=64)
names = st.lists(st.text(max_size=20).filter(lambda s: "\x00" not in s), max_size=12)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
frame = st.text(max_size=10).filter(lambda s: "\x00" not in s)


def same(a, b) -> bool:
    """Bit-for-bit equality of two float sequences (NaN payloads included)."""
    bits = [np.asarray(x, np.float64).view(np.uint64) for x in (a, b)]
    return np.array_equal(*bits)


@settings(max_examples=150)
@given(stamps, frame, st.lists(doubles, min_size=4, max_size=4), st.lists(doubles, min_size=3, max_size=3),
       st.lists(doubles, min_size=3, max_size=3))
def test_imu_reads_back(stamp, frame_id, q, w, a) -> None:
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame_id
    o = m.orientation
    o.x, o.y, o.z, o.w = q
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = w
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = a
    m.orientation_covariance[0] = 0.5
    f = read_imu(serialize_message(m))
    assert not isinstance(f, Refusal)
    assert (f.sec, f.nanosec) == stamp
    assert same(f.quat, [q[3], q[0], q[1], q[2]]) and same(f.gyro, w) and same(f.accel, a)


@settings(max_examples=150)
@given(stamps, frame, names, st.data())
def test_joint_state_reads_back(stamp, frame_id, joint_names, data) -> None:
    n = len(joint_names)
    pos, vel, eff = (data.draw(st.lists(doubles, min_size=k, max_size=k))
                     for k in (n, data.draw(st.integers(0, n)), 0))
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame_id
    m.name = joint_names
    m.position, m.velocity, m.effort = array.array("d", pos), array.array("d", vel), array.array("d", eff)
    f = read_joint_state(serialize_message(m))
    assert not isinstance(f, Refusal)
    assert (f.sec, f.nanosec) == stamp and f.names == joint_names
    assert same(f.position, pos) and same(f.velocity, vel) and f.effort.shape == (0,)


@settings(max_examples=150)
@given(stamps, st.integers(0, 2**64 - 1), st.sampled_from(["kf", "ground_truth", "x" * 70]), names,
       st.data(), st.lists(st.booleans(), min_size=2, max_size=2),
       st.sampled_from([[], [True, False], [False, True], [True, True]]))
def test_biped_state_reads_back(stamp, tick, source, joint_names, data, contact, switch) -> None:
    n = len(joint_names)
    vec = st.lists(doubles, min_size=3, max_size=3)
    p, v, w = data.draw(vec), data.draw(vec), data.draw(vec)
    q4 = data.draw(st.lists(doubles, min_size=4, max_size=4))
    q, dq = (data.draw(st.lists(doubles, min_size=n, max_size=n)) for _ in range(2))
    m = BipedState()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.tick, m.source, m.name = tick, source, joint_names
    m.pose.position.x, m.pose.position.y, m.pose.position.z = p
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = q4
    m.linear_velocity.x, m.linear_velocity.y, m.linear_velocity.z = v
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = w
    m.position, m.velocity = array.array("d", q), array.array("d", dq)
    m.foot_contact = contact
    m.foot_switch = switch
    f = read_biped_state(serialize_message(m))
    assert not isinstance(f, Refusal)
    assert (f.sec, f.nanosec, f.tick, f.source, f.names) == (*stamp, tick, source, joint_names)
    assert same(f.position, p) and same(f.quat, [q4[3], *q4[:3]]) and same(f.linear_velocity, v)
    assert same(f.angular_velocity, w) and same(f.q, q) and same(f.dq, dq)
    assert f.foot_contact.tolist() == contact and f.foot_switch.tolist() == switch


@settings(max_examples=50)
@given(stamps, frame, st.lists(st.booleans(), min_size=2, max_size=2), doubles)
def test_foot_switches_read_back(stamp, frame_id, pressed, threshold) -> None:
    m = FootSwitches()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame_id
    m.pressed, m.threshold = pressed, threshold
    f = read_foot_switches(serialize_message(m))
    assert not isinstance(f, Refusal)
    assert (f.sec, f.nanosec) == stamp and f.pressed.tolist() == pressed and same([f.threshold], [threshold])


@settings(max_examples=150)
@given(stamps, frame, st.integers(0, 2**64 - 1), names, st.data(), st.integers(0, 255),
       st.sampled_from(["", "0123456789abcdef0123456789abcdef"]))
def test_joint_command_reads_back(stamp, frame_id, tick, joint_names, data, mode, auth) -> None:
    effort = data.draw(st.lists(doubles, min_size=len(joint_names), max_size=len(joint_names)))
    m = JointCommand()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame_id
    m.tick, m.name, m.effort, m.mode, m.auth = tick, joint_names, array.array("d", effort), mode, auth
    f = read_joint_command(serialize_message(m), known_names(joint_names))
    assert not isinstance(f, Refusal)
    assert (f.sec, f.nanosec, f.tick, f.names, f.mode, f.auth) == (*stamp, tick, joint_names, mode, auth)
    assert same(f.effort, effort)


def _full_messages() -> list[tuple[object, bytes]]:
    js = JointState()
    js.name = [f"j{i}" for i in range(10)]
    js.position = array.array("d", range(10))
    bs = BipedState()
    bs.name = js.name
    bs.position = array.array("d", range(10))
    bs.foot_switch = [True, False]
    jc = JointCommand()
    jc.name = js.name
    jc.effort = array.array("d", range(10))
    jc.auth = "0123456789abcdef0123456789abcdef"
    return [(read_joint_command, serialize_message(jc)),
            (read_imu, serialize_message(Imu())), (read_joint_state, serialize_message(js)),
            (read_biped_state, serialize_message(bs)),
            (read_foot_switches, serialize_message(FootSwitches()))]


def test_every_truncation_is_a_cdr_refusal() -> None:
    for reader, data in _full_messages():
        full = reader(data)
        assert not isinstance(full, Refusal)
        # rclpy's buffer can end in bytes past the last field: the message ends where the shortest prefix
        # that still reads does; every shorter prefix must be refused, every longer one read the same
        end = min(cut for cut in range(len(data) + 1) if not isinstance(reader(data[:cut]), Refusal))
        assert end > len(data) - 16
        for cut in range(len(data) + 1):
            r = reader(data[:cut])
            if cut < end:
                assert isinstance(r, Refusal) and r.cause == "cdr", (reader.__name__, cut, r)
            else:
                assert repr(r) == repr(full)


def test_wrong_encapsulation_and_huge_counts_are_refused() -> None:
    for reader, data in _full_messages():
        assert reader(b"\x00\x05" + data[2:]).cause == "cdr"  # type: ignore[union-attr]
        assert reader(b"").cause == "cdr"  # type: ignore[union-attr]
    js = bytearray(_full_messages()[2][1])
    # the name count: after the encapsulation (4), the stamp (8), the empty frame_id (4 + NUL), aligned to 4
    js[20:24] = (2**31).to_bytes(4, "little")
    assert read_joint_state(bytes(js)).cause == "cdr"  # type: ignore[union-attr]


@settings(max_examples=300)
@given(st.binary(max_size=400))
def test_random_bytes_never_raise(data: bytes) -> None:
    for reader in (read_imu, read_joint_state, read_biped_state, read_foot_switches, read_joint_command):
        reader(data)


@settings(max_examples=150)
@given(names, names, stamps, frame)
def test_known_names_read_the_same_as_decoding(model_names, sent_names, stamp, frame_id) -> None:
    """The shortcut for the model's names gives what decoding gives, whether the names match or not."""
    known = known_names(model_names)
    for joint_names in (model_names, sent_names):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = stamp
        m.header.frame_id = frame_id
        m.name = joint_names
        m.position = array.array("d", range(len(joint_names)))
        data = serialize_message(m)
        fast, slow = read_joint_state(data, known), read_joint_state(data)
        assert repr(fast) == repr(slow) and fast.names == joint_names  # type: ignore[union-attr]
        b = BipedState()
        b.name = joint_names
        data = serialize_message(b)
        fast_b, slow_b = read_biped_state(data, known), read_biped_state(data)
        assert fast_b.names == slow_b.names == joint_names  # type: ignore[union-attr]
