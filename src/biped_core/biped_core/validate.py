"""Input validation of everything that enters a node from the network: pure checks on plain values.

A node shell takes the fields of a received message as plain Python values (lists, floats, ints, strings,
raw bytes) and passes them here; each check returns either the data (numpy arrays, ints) or a `Refusal`
saying why not. The shell then keeps its last valid value, counts the refusal per topic and cause and logs
it (biped_ros.refusals). Nothing here raises on any input: every check is total over its argument types
(arbitrary lengths, NaN, +-inf, huge values, odd strings, random bytes).

Causes (`CAUSES`):
- "length": an array of the wrong number of elements;
- "names": joint names not the model's, in the model's order (unknown, missing, duplicated or reordered);
- "non_finite": NaN or +-inf;
- "magnitude": finite but beyond a plausible bound (the bounds are the caller's config, never literals here);
- "tick_range": a tick that is negative, beyond `MAX_TICK`, or too far ahead of the node's latest;
- "stamp_range": a header stamp that is negative, has nanosec >= 1e9, or lies beyond `MAX_TICK`;
- "cdr": serialized bytes too short for the header or with an unknown encapsulation;
- "value": a value of the wrong type or not one of the allowed ones (a gait name, a text field);
- "exception": an unexpected exception in a callback (the last-resort guard, biped_ros.refusals).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from biped_core.ticks import NS_PER_TICK, TICKS_PER_SECOND

# "unsigned" / "forged": a message without / with a wrong run MAC (biped_core.authority)
CAUSES = ("length", "names", "non_finite", "magnitude", "tick_range", "stamp_range", "cdr", "value",
          "exception", "unsigned", "forged")

MAX_TICK = 10**10  # ticks (115 days of sim time): the largest tick any message may carry
NS_PER_SECOND = 1_000_000_000
T = TypeVar("T")


@dataclass(frozen=True)
class Refusal:
    """Why a message was refused: `cause` one of CAUSES, `detail` a short human-readable text."""

    cause: str
    detail: str

    def __post_init__(self) -> None:
        if self.cause not in CAUSES:
            raise ValueError(f"unknown refusal cause {self.cause!r}")


def refused(value: object) -> bool:
    """True if `value` is a Refusal (the result of a check that did not pass)."""
    return isinstance(value, Refusal)


def short(value: object, limit: int = 60) -> str:
    """repr of `value` cut to `limit` characters (a refusal's detail never carries a huge string)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def vector(values: Any, n: int, bound: float, what: str) -> np.ndarray | Refusal:
    """(n,) float64 array of `values`, every |x| <= `bound`; or the Refusal (length, non_finite,
    magnitude, value: not numbers)."""
    try:
        a = np.array(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        return Refusal("value", f"{what}: not numbers")
    if a.shape != (n,):
        return Refusal("length", f"{what}: {a.size} elements, expected {n}")
    if all(-bound <= x <= bound for x in a.tolist()):  # the common case, fast; NaN compares false
        return a
    if not np.all(np.isfinite(a)):
        return Refusal("non_finite", f"{what}: {short(a.tolist())}")
    return Refusal("magnitude", f"{what}: |x| = {float(np.max(np.abs(a))):.3g} > {bound:.3g}")


def scalar(value: Any, bound: float, what: str, lo: float | None = None) -> float | Refusal:
    """float(value) with |value| <= bound (and value >= lo if given); or the Refusal."""
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        return Refusal("value", f"{what}: {short(value)} is not a number")
    if not math.isfinite(x):
        return Refusal("non_finite", f"{what}: {x}")
    if abs(x) > bound or (lo is not None and x < lo):
        low = f"{lo:.3g}" if lo is not None else f"{-bound:.3g}"
        return Refusal("magnitude", f"{what}: {x:.3g} outside [{low}, {bound:.3g}]")
    return x


def bools(values: Any, n: int, what: str) -> np.ndarray | Refusal:
    """(n,) bool array of `values` (anything truthy); or the length Refusal."""
    try:
        a = np.array([bool(v) for v in values], dtype=bool)
    except TypeError:
        return Refusal("value", f"{what}: not a sequence")
    if a.shape != (n,):
        return Refusal("length", f"{what}: {a.size} elements, expected {n}")
    return a


def names_in_order(names: Iterable[Any], expected: Sequence[str], what: str) -> Refusal | None:
    """None if `names` are exactly `expected` (the model's joint order); else the names Refusal naming the
    first problem: wrong count, duplicates, unknown names or another order."""
    got = list(names)
    if got == list(expected):
        return None
    if len(got) != len(expected):
        return Refusal("names", f"{what}: {len(got)} names, expected {len(expected)}")
    if len(set(got)) != len(got):
        return Refusal("names", f"{what}: duplicated names")
    unknown = [g for g in got if g not in expected]
    if unknown:
        return Refusal("names", f"{what}: unknown {short(unknown[:3])}")
    return Refusal("names", f"{what}: not in the model's order")


def quaternion(values: Any, tol: float, what: str) -> np.ndarray | Refusal:
    """(4,) w x y z quaternion with | |q| - 1 | <= tol; or the Refusal (length, non_finite, magnitude)."""
    q = vector(values, 4, 1.0 + tol, what)
    if isinstance(q, Refusal):
        return q
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > tol:
        return Refusal("magnitude", f"{what}: norm {norm:.6g}, expected 1 +- {tol:.3g}")
    return q


def text(value: Any, max_len: int, what: str, allowed: Sequence[str] | None = None) -> str | Refusal:
    """`value` as a str of at most `max_len` characters (and one of `allowed` if given); else the value
    Refusal (its detail cut short)."""
    if not isinstance(value, str):
        return Refusal("value", f"{what}: not a string")
    if len(value) > max_len:
        return Refusal("value", f"{what}: {len(value)} characters, at most {max_len}")
    if allowed is not None and value not in allowed:
        return Refusal("value", f"{what}: {short(value)} is not one of {'|'.join(allowed)}")
    return value


def tick(value: Any, what: str, latest: int = -1, max_lead: int | None = None) -> int | Refusal:
    """The tick `value` if 0 <= value <= MAX_TICK and, when `max_lead` is given and the node has a
    `latest` tick (>= 0), value <= latest + max_lead; else the tick_range Refusal. Stale ticks (below
    `latest`) pass: the lockstep gates drop or repeat them."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        return Refusal("value", f"{what}: tick {short(value)} is not an integer")
    k = int(value)
    if not 0 <= k <= MAX_TICK:
        return Refusal("tick_range", f"{what}: tick {short(k)} outside [0, {MAX_TICK}]")
    if max_lead is not None and latest >= 0 and k > latest + max_lead:
        return Refusal("tick_range", f"{what}: tick {k} more than {max_lead} ahead of {latest}")
    return k


def stamp_tick(sec: Any, nanosec: Any, what: str, latest: int = -1,
               max_lead: int | None = None) -> int | Refusal:
    """Tick of a header stamp (sec, nanosec) (the tick at or before it), checked as `tick`; a negative
    sec or a nanosec outside [0, 1e9) is a stamp_range Refusal."""
    try:
        s, ns = int(sec), int(nanosec)
    except (TypeError, ValueError, OverflowError):
        return Refusal("value", f"{what}: stamp {short((sec, nanosec))} is not integers")
    if s < 0 or not 0 <= ns < NS_PER_SECOND:
        return Refusal("stamp_range", f"{what}: stamp {short((s, ns))}")
    k = s * TICKS_PER_SECOND + ns // NS_PER_TICK
    if k > MAX_TICK:
        return Refusal("stamp_range", f"{what}: stamp {short((s, ns))} beyond tick {MAX_TICK}")
    checked = tick(k, what, latest, max_lead)
    if isinstance(checked, Refusal):
        return Refusal("stamp_range", checked.detail)
    return checked


_STAMP_LE, _STAMP_BE = struct.Struct("<iI"), struct.Struct(">iI")
CDR_HEADER = 4  # bytes of the encapsulation header before the first field


def cdr_stamp(data: bytes | bytearray | memoryview, what: str) -> tuple[int, int] | Refusal:
    """(sec, nanosec) of the builtin_interfaces/Time at the start of a serialized (CDR) message: after
    the 4-byte encapsulation header (byte 1 odd: little endian) int32 sec and uint32 nanosec. The cdr
    Refusal if the bytes are too short or the encapsulation kind is not plain CDR (0x00 0x00/0x01)."""
    raw = bytes(data[: CDR_HEADER + _STAMP_LE.size])
    if len(raw) < CDR_HEADER + _STAMP_LE.size:
        return Refusal("cdr", f"{what}: {len(raw)} bytes, too short for a header stamp")
    if raw[0] != 0 or raw[1] > 1:
        return Refusal("cdr", f"{what}: encapsulation {raw[:2].hex()} is not CDR")
    sec, nanosec = (_STAMP_LE if raw[1] & 1 else _STAMP_BE).unpack_from(raw, CDR_HEADER)
    return int(sec), int(nanosec)


def first_refusal(*results: object) -> Refusal | None:
    """The first Refusal among `results`, or None when every check passed."""
    for r in results:
        if isinstance(r, Refusal):
            return r
    return None


def ok(result: T | Refusal) -> T:
    """`result` known not to be a Refusal (after `first_refusal` returned None): narrows its type."""
    assert not isinstance(result, Refusal)
    return result
