"""The controller's 1 kHz messages, /state_estimate (biped_msgs/BipedState) and /joint_command
(biped_msgs/JointCommand), as CDR bytes laid out once and rewritten in place each tick (biped_core.cdr_write:
why and how; the sim's messages are biped_sim.state_cdr). No rclpy here: the nodes publish the bytes, and
src/biped_mpc/test/test_controller_cdr.py checks them against rclpy's deserialization of the same message
built field by field.

The run MAC (`auth`, biped_core.authority) has the same length all run (32 hex digits, or "" unsigned): the
node computes it from the content (biped_ros.authority) and passes it to `encode`. What varies in length
between ticks (an estimate's `source` or foot switches, which are fixed for a run in practice) gets a layout
of its own.
"""

from __future__ import annotations

import numpy as np
from biped_core.cdr_write import CdrBuffer, CdrLayout

FloatArray = np.ndarray
Bools = np.ndarray | list[bool]


class _AuthField:
    """The trailing `auth` string of a layout: its text bytes' offset and length."""

    def __init__(self, layout: CdrLayout, length: int) -> None:
        self.offset = layout.string("0" * length) + 4
        self.length = length

    def write(self, buf: CdrBuffer, auth: str) -> None:
        if len(auth) != self.length:
            raise ValueError(f"a run MAC of {len(auth)} characters in a layout for {self.length}")
        buf.buf[self.offset:self.offset + self.length] = auth.encode("ascii")


class JointCommandCdr:
    """biped_msgs/JointCommand for the model's joint names (header.frame_id empty)."""

    def __init__(self, names: list[str], auth_length: int) -> None:
        self.names = names
        layout = CdrLayout()
        self._stamp = layout.header("")
        tick = layout.u64(0)
        layout.seq_string(names)
        effort = layout.seq_f64(np.zeros(len(names)))
        mode = layout.u8(0)
        self._auth = _AuthField(layout, auth_length)
        self.msg = CdrBuffer(layout)
        self._tick, self._effort = self.msg.u64(tick), self.msg.f64(effort, len(names))
        self._mode = self.msg.u8(mode, 1)

    def encode(self, sec: int, nanosec: int, tick: int, tau: FloatArray, mode: int, auth: str) -> bytes:
        """tau (n,) N m in the names' order; mode JointCommand.MODE_*; auth the run MAC ("" unsigned)."""
        self.msg.stamp(self._stamp, sec, nanosec)
        self._tick[0] = tick
        self._effort[:] = tau
        self._mode[0] = mode
        self._auth.write(self.msg, auth)
        return self.msg.bytes()


class BipedStateCdr:
    """biped_msgs/BipedState in frame "odom" for the model's joint names; one layout per (source, number of
    foot switches, MAC length) seen."""

    def __init__(self, names: list[str]) -> None:
        self.names = names
        self._layouts: dict[tuple[str, int, int], _StateLayout] = {}

    def encode(self, sec: int, nanosec: int, tick: int, source: str, numbers: FloatArray, q: FloatArray,
               dq: FloatArray, foot_contact: Bools, foot_switch: Bools | None, auth: str) -> bytes:
        """numbers (13,): position (3) m, quaternion x y z w (4), linear (3) m/s and angular (3) rad/s
        velocity, world; q, dq (n,); foot_contact (2,) bool; foot_switch (2,) bool or None (none)."""
        switches = 0 if foot_switch is None else len(foot_switch)
        key = (source, switches, len(auth))
        lay = self._layouts.get(key)
        if lay is None:
            lay = self._layouts[key] = _StateLayout(self.names, *key)
        m = lay.msg
        m.stamp(lay.stamp, sec, nanosec)
        lay.tick[0] = tick
        lay.numbers[:] = numbers
        lay.q[:] = q
        lay.dq[:] = dq
        lay.contact[:] = foot_contact
        if foot_switch is not None:
            lay.switch[:] = foot_switch
        lay.auth.write(m, auth)
        return m.bytes()


class _StateLayout:
    def __init__(self, names: list[str], source: str, switches: int, auth_length: int) -> None:
        n = len(names)
        layout = CdrLayout()
        self.stamp = layout.header("odom")
        tick = layout.u64(0)
        layout.string(source)
        numbers = layout.f64s(np.zeros(13))  # pose (position, orientation x y z w), linear, angular velocity
        layout.seq_string(names)
        q, dq = layout.seq_f64(np.zeros(n)), layout.seq_f64(np.zeros(n))
        contact = layout.bools([False, False])
        layout.u32(switches)
        switch = layout.bools([False] * switches)
        self.auth = _AuthField(layout, auth_length)
        self.msg = CdrBuffer(layout)
        self.tick, self.numbers = self.msg.u64(tick), self.msg.f64(numbers, 13)
        self.q, self.dq = self.msg.f64(q, n), self.msg.f64(dq, n)
        self.contact, self.switch = self.msg.u8(contact, 2), self.msg.u8(switch, switches)
