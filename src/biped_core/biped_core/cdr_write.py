"""Writing fixed-layout ROS 2 messages as CDR without rclpy (the mirror of biped_core.cdr, which reads them).

Why: a 1 kHz node's `Publisher.publish(msg)` first converts the Python message field by field into a C
struct, then Fast DDS serializes it; a `bytes` message skips both (rclpy's `publish` sends bytes as the
serialized message, `publish_raw`). The sim's per-tick messages have a layout fixed for the run (the same
joint names, frame ids and array lengths every tick), so each is laid out once, here, and each tick only
its changing numbers are written into that buffer at offsets known from the layout.

Layout (as `biped_core.cdr` reads it, little endian): the encapsulation header 00 01 00 00, then the fields
in declaration order, each primitive aligned to its own size counted from the end of that header; a string
is a uint32 length (NUL included), the bytes and the NUL; a sequence is a uint32 count then the elements;
a fixed array has no count. The tests compare every message against `rclpy.serialization`, byte for byte.
"""

from __future__ import annotations

import struct

import numpy as np

from biped_core.validate import CDR_HEADER

LITTLE_ENDIAN_HEADER = b"\x00\x01\x00\x00"  # plain CDR, little endian, no options
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec


class CdrLayout:
    """Lays out one message field by field (call the methods in the message's declaration order); each
    returns the byte offset of what it wrote, for :class:`CdrBuffer` to write into each tick."""

    def __init__(self) -> None:
        self.buf = bytearray(LITTLE_ENDIAN_HEADER)

    def _align(self, size: int) -> int:
        self.buf += bytes((-(len(self.buf) - CDR_HEADER)) % size)
        return len(self.buf)

    def _pack(self, fmt: str, value: int) -> int:
        """One primitive (struct format character `fmt`), aligned to its size."""
        s = struct.Struct("<" + fmt)
        off = self._align(s.size)
        self.buf += s.pack(value)
        return off

    def u8(self, v: int = 0) -> int:
        return self._pack("B", v)

    def bools(self, values: list[bool]) -> int:
        """bool[N] (a fixed array): offset of the first."""
        off = len(self.buf)
        self.buf += bytes(bool(v) for v in values)
        return off

    def i32(self, v: int = 0) -> int:
        return self._pack("i", v)

    def u32(self, v: int = 0) -> int:
        return self._pack("I", v)

    def u64(self, v: int = 0) -> int:
        return self._pack("Q", v)

    def f64s(self, values: list[float] | np.ndarray) -> int:
        """float64[N] (a fixed array, or N consecutive float64 fields): offset of the first."""
        off = self._align(8)
        self.buf += np.asarray(values, "<f8").tobytes()
        return off

    def seq_f64(self, values: list[float] | np.ndarray) -> int:
        """float64[] (a sequence): offset of its first element (the count is fixed by `values`)."""
        self.u32(len(values))
        return self.f64s(values) if len(values) else len(self.buf)

    def string(self, s: str) -> int:
        data = s.encode("utf-8")
        off = self.u32(len(data) + 1)
        self.buf += data + b"\x00"
        return off

    def seq_string(self, strings: list[str]) -> int:
        off = self.u32(len(strings))
        for s in strings:
            self.string(s)
        return off

    def header(self, frame_id: str) -> int:
        """std_msgs/Header: the offset of its stamp (sec, nanosec; written by CdrBuffer.stamp)."""
        off = self.i32(0)
        self.u32(0)
        self.string(frame_id)
        return off


class CdrBuffer:
    """A laid-out message's bytes, rewritten in place: `stamp()` and `f64()` views write its changing
    fields, `bytes()` is what to publish (a copy: the buffer is rewritten next tick)."""

    __slots__ = ("buf",)

    def __init__(self, layout: CdrLayout) -> None:
        self.buf = bytearray(layout.buf)

    def f64(self, offset: int, n: int) -> np.ndarray:
        """(n,) float64 view of the buffer at `offset` (from CdrLayout): assigning to it writes the bytes."""
        view: np.ndarray = np.frombuffer(self.buf, "<f8", n, offset)
        return view

    def u8(self, offset: int, n: int) -> np.ndarray:
        """(n,) uint8 view (bools: 0 or 1)."""
        view: np.ndarray = np.frombuffer(self.buf, np.uint8, n, offset)
        return view

    def u64(self, offset: int) -> np.ndarray:
        """(1,) uint64 view."""
        view: np.ndarray = np.frombuffer(self.buf, "<u8", 1, offset)
        return view

    def stamp(self, offset: int, sec: int, nanosec: int) -> None:
        _STAMP.pack_into(self.buf, offset, sec, nanosec)

    def bytes(self) -> bytes:
        return bytes(self.buf)


class TfMessageCdr:
    """tf2_msgs/TFMessage of fixed frame pairs (parent, child), every transform stamped alike: per message
    the stamp and each transform's translation and rotation."""

    def __init__(self, frames: list[tuple[str, str]]) -> None:
        layout = CdrLayout()
        layout.u32(len(frames))
        self._stamps, poses = [], []
        for parent, child in frames:  # geometry_msgs/TransformStamped
            self._stamps.append(layout.header(parent))
            layout.string(child)
            poses.append(layout.f64s(np.zeros(7)))  # translation x y z, rotation x y z w
        self.msg = CdrBuffer(layout)
        self._poses = [self.msg.f64(o, 7) for o in poses]

    def encode(self, sec: int, nanosec: int, xyz: np.ndarray, quat_wxyz: np.ndarray) -> bytes:
        """xyz (n, 3) m and quat_wxyz (n, 4) w x y z of the n transforms, in the frames' order."""
        if len(xyz) != len(self._poses) or len(quat_wxyz) != len(self._poses):
            raise ValueError(f"{len(xyz)} / {len(quat_wxyz)} poses for {len(self._poses)} transforms")
        for off in self._stamps:
            self.msg.stamp(off, sec, nanosec)
        for pose, p, q in zip(self._poses, xyz, quat_wxyz, strict=True):
            pose[:3] = p
            pose[3:6] = q[1:]
            pose[6] = q[0]
        return self.msg.bytes()
