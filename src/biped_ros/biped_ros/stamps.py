"""Header stamps of sim ticks: builtin_interfaces/Time <-> tick, through biped_core.ticks (1 tick = 1 ms)."""

from __future__ import annotations

import struct

from biped_core.ticks import sec_nanosec_to_tick, tick_to_sec_nanosec
from builtin_interfaces.msg import Time


def tick_to_stamp(tick: int, stamp: Time | None = None) -> Time:
    """Fill `stamp` (a new Time if None) with the stamp of sim tick `tick` and return it."""
    stamp = stamp or Time()
    stamp.sec, stamp.nanosec = tick_to_sec_nanosec(tick)
    return stamp


def stamp_to_tick(stamp: Time) -> int:
    """Tick of a header stamp (the tick at or before it)."""
    return sec_nanosec_to_tick(stamp.sec, stamp.nanosec)


def raw_header_tick(data: bytes) -> int:
    """Tick of a serialized (CDR) message that starts with std_msgs/Header, without deserializing it:
    after the 4-byte encapsulation header come int32 sec and uint32 nanosec of the stamp."""
    sec, nanosec = (_STAMP_LE if data[1] & 1 else _STAMP_BE).unpack_from(data, 4)  # odd kind: little endian
    return sec_nanosec_to_tick(sec, nanosec)


_STAMP_LE, _STAMP_BE = struct.Struct("<iI"), struct.Struct(">iI")
