"""Sim ticks, seconds and ROS stamps: the one place that converts between them (docs/DESIGN.md, "Time").

The physics step is 1 ms; tick k is sim time t = k * 1 ms, and every message of the control loop carries
tick k as `tick` or as a header stamp of exactly k ms. ROS-free: a stamp is handled as its two integer fields
(`sec`, `nanosec`), so the nodes fill a builtin_interfaces/Time with `stamp.sec, stamp.nanosec =
tick_to_sec_nanosec(k)` and the bag tools use `tick_to_ns`.

`tick_to_seconds(k)` is `k * 1e-3` exactly (not `k / 1000`, which differs in the last bit for some k): the
plain loop and every node compute the controller's time this one way, so their runs agree bit for bit.
"""

from __future__ import annotations

PHYSICS_DT = 1e-3  # s, one tick
TICKS_PER_SECOND = 1000
NS_PER_TICK = 1_000_000


def tick_to_seconds(tick: int) -> float:
    """Sim time (s) of tick `tick`: `tick * 1e-3`, the float every core is given."""
    return tick * PHYSICS_DT


def seconds_to_tick(t: float) -> int:
    """Nearest tick of sim time `t` (s)."""
    return int(round(t * TICKS_PER_SECOND))


def tick_to_sec_nanosec(tick: int) -> tuple[int, int]:
    """(sec, nanosec) of the header stamp of tick `tick` (tick >= 0)."""
    sec, ms = divmod(int(tick), TICKS_PER_SECOND)
    return sec, ms * NS_PER_TICK


def sec_nanosec_to_tick(sec: int, nanosec: int) -> int:
    """Tick of a stamp (sec, nanosec); a stamp between ticks gives the tick before it."""
    return int(sec) * TICKS_PER_SECOND + int(nanosec) // NS_PER_TICK


def tick_to_ns(tick: int) -> int:
    """Nanoseconds of sim time of tick `tick` (bag log times)."""
    return int(tick) * NS_PER_TICK


def ns_to_tick(ns: int) -> int:
    """Tick of a time in nanoseconds (the tick at or before it)."""
    return int(ns) // NS_PER_TICK


def period_ticks(period_s: float, physics_dt: float = PHYSICS_DT) -> int:
    """Number of physics ticks in `period_s`; ValueError if it is not a positive integer multiple of the
    physics step (dm_control's compute_n_steps rule), e.g. the 30 ms MPC period -> 30."""
    n = round(period_s / physics_dt)
    if n < 1 or abs(n * physics_dt - period_s) > 1e-9:
        raise ValueError(f"period {period_s} s is not an integer multiple of the physics step {physics_dt} s")
    return n


class TickSchedule:
    """Something done once per `period` ticks of sim time, driven by the ticks a node processes (not by a
    wall timer): `due(k)` is true for the first tick seen in each window [n * period, (n + 1) * period),
    so a node that skips ticks (the MPC sees one in 30) still reports once per window, and a node that
    sees a tick twice (a re-published tick 0) reports once."""

    def __init__(self, period: int) -> None:
        if period < 1:
            raise ValueError(f"TickSchedule period {period}: need at least 1 tick")
        self.period = period
        self._window = -1

    def due(self, tick: int) -> bool:
        """True (and the window is taken) if tick `tick` opens a window not reported yet."""
        w = int(tick) // self.period
        if w <= self._window:
            return False
        self._window = w
        return True
