"""biped_mpc.controller_cdr through ros_io.estimate_to_cdr / command_to_cdr against the messages the nodes
published before they sent bytes (built field by field, estimate_to_msg / command_msg below, then
biped_ros.authority.sign): the bytes deserialize (rclpy) to the same message, floats bit for bit, MAC
included, signed and unsigned, over several ticks of one encoder; and the subscribers' path
(biped_core.cdr + verify_fields) accepts them."""

from __future__ import annotations

import array

import numpy as np
import pytest
from biped_core.authority import Authority, new_key
from biped_core.cdr import known_names, read_biped_state
from biped_mpc.controller_cdr import BipedStateCdr, JointCommandCdr
from biped_mpc.ros_io import command_to_cdr, estimate_to_cdr
from biped_mpc.state import BodyEstimate
from biped_ros.authority import sign, verify, verify_fields
from biped_ros.stamps import tick_to_stamp
from rclpy.serialization import deserialize_message

from biped_msgs.msg import BipedState, JointCommand

NAMES = [f"{side}_{j}" for side in ("left", "right") for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee",
                                                               "ankle")]


# the messages as the nodes built them field by field before they published bytes (the reference)
def estimate_to_msg(est: BodyEstimate, msg: BipedState, names: list[str]) -> BipedState:
    msg.header.frame_id = "odom"
    tick_to_stamp(est.tick, msg.header.stamp)
    msg.tick = int(est.tick)
    msg.source = est.source
    p = msg.pose.position
    p.x, p.y, p.z = est.position.tolist()  # Python floats
    o = msg.pose.orientation
    o.w, o.x, o.y, o.z = est.quat.tolist()  # Python floats
    lv, av = msg.linear_velocity, msg.angular_velocity
    lv.x, lv.y, lv.z = est.linear_velocity.tolist()  # Python floats
    av.x, av.y, av.z = est.angular_velocity.tolist()  # Python floats
    if msg.name is not names:  # the same list every tick: assigned once
        msg.name = names
    msg.position = array.array("d", est.q.tobytes())
    msg.velocity = array.array("d", est.dq.tobytes())
    msg.foot_contact = [bool(c) for c in est.foot_contact]
    msg.foot_switch = [] if est.foot_switch is None else [bool(c) for c in est.foot_switch]
    return msg


def command_msg(tick: int, names: list[str], tau: np.ndarray, mode: int, msg: JointCommand) -> JointCommand:
    tick_to_stamp(tick, msg.header.stamp)
    msg.tick = int(tick)
    if msg.name is not names:
        msg.name = names
    msg.effort = array.array("d", tau.tobytes())
    msg.mode = int(mode)
    return msg


def _bits(values) -> bytes:
    return np.asarray(values, np.float64).tobytes()


def _estimate(rng, tick: int, switches: bool, source: str) -> BodyEstimate:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return BodyEstimate(tick, rng.normal(size=3), q, rng.normal(size=3), rng.normal(size=3),
                        rng.normal(size=10), rng.normal(size=10),
                        rng.random(2) if source == "ground_truth" else rng.random(2) > 0.5, source,
                        (rng.random(2) > 0.5) if switches else None)


@pytest.mark.parametrize("signed", [False, True])
@pytest.mark.parametrize("switches", [False, True])
@pytest.mark.parametrize("source", ["kf", "ground_truth"])
def test_estimate_bytes_are_the_signed_message(signed, switches, source) -> None:
    rng = np.random.default_rng(7)
    auth = Authority(new_key() if signed else None)
    enc = BipedStateCdr(NAMES)
    for tick in (0, 1, 12_345, 2_000_000):
        est = _estimate(rng, tick, switches, source)
        raw = estimate_to_cdr(est, enc, auth)
        want = sign(auth, "/state_estimate", estimate_to_msg(est, BipedState(), NAMES))
        got = deserialize_message(raw, BipedState)
        assert got == want
        for a, b in ((got.position, want.position), (got.velocity, want.velocity)):
            assert _bits(a) == _bits(b)
        p, o = got.pose.position, got.pose.orientation
        assert _bits([p.x, p.y, p.z, o.w, o.x, o.y, o.z]) == _bits([*est.position, *est.quat])
        assert verify(auth, "/state_estimate", got) is None
        fields = read_biped_state(raw, known_names(NAMES))  # what the MPC and low level read
        assert verify_fields(auth, fields) is None
        assert fields.tick == tick and _bits(fields.q) == _bits(est.q)
    if signed:  # a changed joint velocity breaks the MAC
        forged = bytearray(raw)
        at = raw.index(_bits(est.dq))
        forged[at] ^= 1
        f = read_biped_state(bytes(forged), known_names(NAMES))
        assert _bits(f.dq) != _bits(est.dq) and verify_fields(auth, f) is not None


@pytest.mark.parametrize("signed", [False, True])
def test_command_bytes_are_the_signed_message(signed) -> None:
    rng = np.random.default_rng(3)
    auth = Authority(new_key() if signed else None)
    enc = JointCommandCdr(NAMES, 32 if signed else 0)
    for tick, mode in ((0, 0), (5, 1), (999_999, 0)):
        tau = rng.normal(size=10) * 20
        raw = command_to_cdr(tick, tau, mode, enc, auth)
        want = sign(auth, "/joint_command", command_msg(tick, NAMES, tau, mode, JointCommand()))
        got = deserialize_message(raw, JointCommand)
        assert got == want and _bits(got.effort) == _bits(tau)
        assert verify(auth, "/joint_command", got) is None


def test_a_mac_of_another_length_is_an_error() -> None:
    enc = JointCommandCdr(NAMES, 0)
    with pytest.raises(ValueError, match="run MAC"):
        command_to_cdr(1, np.zeros(10), 0, enc, Authority(new_key()))
