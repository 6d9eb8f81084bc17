"""Reading serialized ROS 2 messages (plain CDR, XCDR1) without rclpy: the 1 kHz nodes take their hot-path
topics raw and read the few fields they use here, instead of letting rclpy build a Python message object
(`deserialize_message` of a sensor_msgs/Imu costs ~70 us here, mostly its three covariance arrays).

Layout (OMG CDR as Fast DDS writes it for ROS 2): a 4-byte encapsulation header (0x00 0x01: little endian,
0x00 0x00: big endian, then two option bytes), then the fields in declaration order, each primitive aligned
to its own size counted from the end of that header; a string is a uint32 length (NUL included), the
bytes and the NUL; a sequence is a uint32 count then the elements; fixed arrays have no count.

Every reader is total: bytes that are too short, an unknown encapsulation, an absurd sequence count or a
string without its NUL give a "cdr" `Refusal`, never an exception. The values are the same doubles rclpy
would have produced (bit for bit: tests compare against `rclpy.serialization` on random messages).
"""

from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from biped_core.validate import CDR_HEADER, Refusal

_MAX_TEXT = 4096  # bytes: longest string (joint name, frame id) a reader accepts


class _Truncated(Exception):
    """Raised inside a reader, turned into a cdr Refusal at its boundary."""


# per byte order (encapsulation byte 1: 0 big, 1 little endian): uint32, int32, uint64, float64
_CODECS = {little: (struct.Struct(e + "I"), struct.Struct(e + "i"), struct.Struct(e + "Q"),
                    np.dtype(e + "f8"))
           for little, e in ((0, ">"), (1, "<"))}
Bytes = bytes | bytearray | memoryview


class CdrReader:
    """A cursor over one serialized message: call the readers in field order."""

    __slots__ = ("data", "pos", "end", "_u32", "_i32", "_u64", "_f64")

    def __init__(self, data: bytes | bytearray | memoryview) -> None:
        self.data = data if isinstance(data, bytes) else bytes(data)
        if len(self.data) < CDR_HEADER or self.data[0] != 0 or self.data[1] > 1:
            raise _Truncated(f"encapsulation {self.data[:2].hex()} is not plain CDR"
                             if len(self.data) >= 2 else f"{len(self.data)} bytes")
        self._u32, self._i32, self._u64, self._f64 = _CODECS[self.data[1]]
        self.pos, self.end = CDR_HEADER, len(self.data)

    def _take(self, size: int, align: int) -> int:
        """The offset of the next `size` bytes aligned to `align`, advancing past them."""
        pos = self.pos + (-(self.pos - CDR_HEADER)) % align
        if pos + size > self.end:
            raise _Truncated(f"{self.end} bytes, a field needs {pos + size}")
        self.pos = pos + size
        return pos

    def u8(self) -> int:
        return self.data[self._take(1, 1)]

    def boolean(self) -> bool:
        return self.u8() != 0

    def u32(self) -> int:
        return int(self._u32.unpack_from(self.data, self._take(4, 4))[0])

    def i32(self) -> int:
        return int(self._i32.unpack_from(self.data, self._take(4, 4))[0])

    def u64(self) -> int:
        return int(self._u64.unpack_from(self.data, self._take(8, 8))[0])

    def f64s(self, n: int) -> np.ndarray:
        """(n,) float64: a fixed array (or the body of a sequence)."""
        if n == 0:
            return np.zeros(0)
        return np.frombuffer(self.data, self._f64, n, self._take(8 * n, 8)).astype(np.float64)

    def count(self, element_size: int) -> int:
        """A sequence's element count, refused when the rest of the message could not hold it."""
        n = self.u32()
        if n * element_size > self.end - self.pos:
            raise _Truncated(f"a sequence of {n} elements in {self.end - self.pos} bytes")
        return n

    def seq_f64(self) -> np.ndarray:
        return self.f64s(self.count(8))

    def seq_bool(self) -> np.ndarray:
        """bool[] (a sequence) as a (n,) bool array."""
        n = self.count(1)
        start = self._take(n, 1)
        out: np.ndarray = np.frombuffer(self.data, np.uint8, n, start) != 0
        return out

    def string(self) -> str:
        n = self.count(1)
        if n == 0 or n > _MAX_TEXT + 1:
            raise _Truncated(f"a string of length field {n}")
        start = self._take(n, 1)
        if self.data[start + n - 1] != 0:
            raise _Truncated("a string without its NUL")
        return self.data[start:start + n - 1].decode("utf-8", errors="replace")

    def seq_string(self, known: KnownNames | None = None) -> list[str]:
        """string[]. When the bytes are those of `known` (the model's joint names, the usual case at 1 kHz),
        its list is returned without decoding."""
        if known is not None:
            pos = self.pos + (-(self.pos - CDR_HEADER)) % 4
            if self.data.startswith(known.blob, pos):
                self.pos = pos + len(known.blob)
                return known.names
        return [self.string() for _ in range(self.count(5))]  # each: 4-byte length + NUL at least

    def stamp_and_frame(self) -> tuple[int, int, str]:
        """std_msgs/Header: (stamp sec, stamp nanosec, frame_id)."""
        sec, nanosec = self.i32(), self.u32()
        return sec, nanosec, self.string()


class KnownNames(NamedTuple):
    """A string[] expected on the wire: `names` and `blob`, their little-endian CDR bytes (count, then each
    string's length, bytes and NUL, padded to 4), as they appear from any 4-byte aligned offset."""

    names: list[str]
    blob: bytes


def known_names(names: list[str]) -> KnownNames:
    """The KnownNames of `names` (the model's joint order), for the readers' `known` argument."""
    blob = bytearray(struct.pack("<I", len(names)))
    for name in names:
        blob += b"\0" * (-len(blob) % 4)
        raw = name.encode("utf-8") + b"\0"
        blob += struct.pack("<I", len(raw)) + raw
    return KnownNames(list(names), bytes(blob))


class ImuFields(NamedTuple):
    """sensor_msgs/Imu: stamp (sec, nanosec), quat (4,) w x y z, gyro (3,) rad/s, accel (3,) m/s^2."""

    sec: int
    nanosec: int
    quat: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray


class JointStateFields(NamedTuple):
    """sensor_msgs/JointState: stamp, names, position (n,) rad, velocity (n,) rad/s, effort (n,) N m."""

    sec: int
    nanosec: int
    names: list[str]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class BipedStateFields(NamedTuple):
    """biped_msgs/BipedState: stamp, tick, source, position (3,), quat (4,) w x y z, linear and angular
    velocity (3,), joint names, q (n,), dq (n,), foot_contact (2,) bool, foot_switch (0,) or (2,) bool (the
    contact switches; empty without them), auth (the run MAC)."""

    sec: int
    nanosec: int
    tick: int
    source: str
    position: np.ndarray
    quat: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    names: list[str]
    q: np.ndarray
    dq: np.ndarray
    foot_contact: np.ndarray
    foot_switch: np.ndarray
    auth: str


class JointCommandFields(NamedTuple):
    """biped_msgs/JointCommand: stamp, tick, joint names, effort (n,) N m, mode, auth (the run MAC)."""

    sec: int
    nanosec: int
    tick: int
    names: list[str]
    effort: np.ndarray
    mode: int
    auth: str


class FootSwitchFields(NamedTuple):
    """biped_msgs/FootSwitches: stamp (sec, nanosec), pressed (2,) bool [left, right], threshold N."""

    sec: int
    nanosec: int
    pressed: np.ndarray
    threshold: float


def _xyzw_to_wxyz(r: CdrReader) -> np.ndarray:
    x, y, z, w = r.f64s(4)
    return np.array([w, x, y, z])


def read_imu(data: Bytes) -> ImuFields | Refusal:
    """The fields of a serialized sensor_msgs/Imu (covariances skipped), or the cdr Refusal."""
    try:
        r = CdrReader(data)
        sec, nanosec, _ = r.stamp_and_frame()
        quat = _xyzw_to_wxyz(r)
        r.f64s(9)
        gyro = r.f64s(3)
        r.f64s(9)
        accel = r.f64s(3)
        r.f64s(9)
    except _Truncated as e:
        return Refusal("cdr", f"sensor_msgs/Imu: {e}")
    return ImuFields(sec, nanosec, quat, gyro, accel)


def read_joint_state(data: Bytes, known: KnownNames | None = None) -> JointStateFields | Refusal:
    """The fields of a serialized sensor_msgs/JointState, or the cdr Refusal (known: CdrReader.seq_string)."""
    try:
        r = CdrReader(data)
        sec, nanosec, _ = r.stamp_and_frame()
        names = r.seq_string(known)
        position, velocity, effort = r.seq_f64(), r.seq_f64(), r.seq_f64()
    except _Truncated as e:
        return Refusal("cdr", f"sensor_msgs/JointState: {e}")
    return JointStateFields(sec, nanosec, names, position, velocity, effort)


def read_biped_state(data: Bytes, known: KnownNames | None = None) -> BipedStateFields | Refusal:
    """The fields of a serialized biped_msgs/BipedState, or the cdr Refusal (`known`: as read_joint_state)."""
    try:
        r = CdrReader(data)
        sec, nanosec, _ = r.stamp_and_frame()
        tick = r.u64()
        source = r.string()
        position = r.f64s(3)
        quat = _xyzw_to_wxyz(r)
        lin, ang = r.f64s(3), r.f64s(3)
        names = r.seq_string(known)
        q, dq = r.seq_f64(), r.seq_f64()
        contact = np.array([r.boolean(), r.boolean()])
        switch = r.seq_bool()
        auth = r.string()
    except _Truncated as e:
        return Refusal("cdr", f"biped_msgs/BipedState: {e}")
    return BipedStateFields(sec, nanosec, tick, source, position, quat, lin, ang, names, q, dq, contact,
                            switch, auth)


def read_joint_command(data: Bytes, known: KnownNames | None = None) -> JointCommandFields | Refusal:
    """The fields of a serialized biped_msgs/JointCommand, or the cdr Refusal (`known`: as
    read_joint_state)."""
    try:
        r = CdrReader(data)
        sec, nanosec, _ = r.stamp_and_frame()
        tick = r.u64()
        names = r.seq_string(known)
        effort = r.seq_f64()
        mode = r.u8()
        auth = r.string()
    except _Truncated as e:
        return Refusal("cdr", f"biped_msgs/JointCommand: {e}")
    return JointCommandFields(sec, nanosec, tick, names, effort, mode, auth)


def read_foot_switches(data: Bytes) -> FootSwitchFields | Refusal:
    """The fields of a serialized biped_msgs/FootSwitches, or the cdr Refusal."""
    try:
        r = CdrReader(data)
        sec, nanosec, _ = r.stamp_and_frame()
        pressed = np.array([r.boolean(), r.boolean()])
        threshold = float(r.f64s(1)[0])
    except _Truncated as e:
        return Refusal("cdr", f"biped_msgs/FootSwitches: {e}")
    return FootSwitchFields(sec, nanosec, pressed, threshold)
