"""biped_ros.authority: sign and verify the run MAC of the four controlled messages."""

from __future__ import annotations

import array

import pytest
from biped_core.authority import Authority, new_key
from biped_ros.authority import sign, verify
from rclpy.serialization import deserialize_message, serialize_message

from biped_msgs.msg import BipedState, FootWrenches, GaitState, JointCommand

NAMES = [f"j{i}" for i in range(10)]


def _messages():
    cmd = JointCommand(tick=30, name=NAMES, effort=array.array("d", [0.5] * 10))
    est = BipedState(tick=31, name=NAMES, position=array.array("d", [0.1] * 10),
                     velocity=array.array("d", [0.0] * 10), source="kf")
    fw = FootWrenches(tick=30, model=3)
    fw.feet[0].force.z = 100.0
    gs = GaitState(tick=30, gait="walk", horizon_contact=[1] * 20)
    return [("/joint_command", cmd, lambda m: m.effort.__setitem__(3, 0.6)),
            ("/state_estimate", est, lambda m: setattr(m.pose.position, "x", 0.01)),
            ("/foot_wrenches", fw, lambda m: setattr(m.feet[1].force, "z", 1.0)),
            ("/gait_state", gs, lambda m: setattr(m, "phase", 0.5))]


@pytest.mark.parametrize("case", range(4))
def test_signed_passes_changed_or_unsigned_is_refused(case: int) -> None:
    auth = Authority(new_key())
    topic, msg, change = _messages()[case]
    assert verify(auth, topic, msg).cause == "unsigned"
    sign(auth, topic, msg)
    assert len(msg.auth) == 32 and verify(auth, topic, msg) is None
    copy = deserialize_message(serialize_message(msg), type(msg))  # what a subscriber gets
    assert verify(auth, topic, copy) is None
    assert verify(Authority(new_key()), topic, msg).cause == "forged"  # another run's key
    change(msg)
    assert verify(auth, topic, msg).cause == "forged"
    msg.tick += 1
    assert verify(auth, topic, msg).cause == "forged"


def test_off_without_a_key() -> None:
    auth = Authority(None)
    for topic, msg, _ in _messages():
        assert sign(auth, topic, msg).auth == "" and verify(auth, topic, msg) is None


def test_a_raw_estimate_verifies_as_the_message_does() -> None:
    """The low level and the MPC take /state_estimate raw (biped_core.cdr): verify_fields on what they read
    accepts the estimator's signed message and refuses a copy with one number changed."""
    from biped_core.cdr import known_names, read_biped_state
    from biped_ros.authority import verify_fields

    auth = Authority(new_key())
    est = _messages()[1][1]
    est.pose.orientation.w = 1.0
    est.foot_contact = [True, False]
    est.foot_switch = [False, True]
    est.header.stamp.sec, est.header.stamp.nanosec = 0, 31_000_000
    sign(auth, "/state_estimate", est)
    fields = read_biped_state(serialize_message(est), known_names(NAMES))
    assert verify_fields(auth, fields) is None  # type: ignore[arg-type]
    for switch in ([True, True], []):  # the contact switches are covered too
        est.foot_switch = switch
        changed = read_biped_state(serialize_message(est), known_names(NAMES))
        assert verify_fields(auth, changed).cause == "forged"  # type: ignore[arg-type,union-attr]
        assert verify(auth, "/state_estimate", est).cause == "forged"
    est.foot_switch = [False, True]
    est.linear_velocity.x = 0.25  # altered after signing
    tampered = read_biped_state(serialize_message(est), known_names(NAMES))
    assert verify_fields(auth, tampered).cause == "forged"  # type: ignore[arg-type,union-attr]
    est.auth = ""
    unsigned = read_biped_state(serialize_message(est))
    assert verify_fields(auth, unsigned).cause == "unsigned"  # type: ignore[arg-type,union-attr]
    assert verify_fields(Authority(None), unsigned) is None  # type: ignore[arg-type]
