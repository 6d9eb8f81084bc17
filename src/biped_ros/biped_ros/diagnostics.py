"""/diagnostics of the nodes: one diagnostic_msgs/DiagnosticArray with one status per publication, at a
fixed rate of sim time.

`DiagnosticsPublisher` publishes a node's status once per `period` of sim time, driven by the ticks the
node processes (`on_tick(k)`, biped_core.ticks.TickSchedule), stamped with that tick: the same count of
messages per second of sim time whatever the wall speed of the run. When the node processes no tick (the
sim waits, a node upstream died) it still reports, from a wall heartbeat (`heartbeat()`, called from the
node's steady wall timer): at most once per HEARTBEAT_S of wall time without a tick-driven message, stamped
with the last tick, its message ending in HEARTBEAT_NOTE, so a starved node's ERROR is seen.

Levels (diagnostic_msgs/DiagnosticStatus): ERROR where something is wrong (the robot fell, the simulation
diverged, the low level is in its safe mode, a lockstep/plan/gait/command wait timed out, or
REFUSALS_ERROR or more inputs were refused), WARN where it is degraded (any refused input, a solver
failure, past safe-mode entries), OK otherwise; each node says which of its values decide
(`level_of`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from biped_core.ticks import TickSchedule
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from biped_ros.stamps import tick_to_stamp

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR  # bytes (ROS byte)
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
REFUSALS_ERROR = 100  # refused inputs since the start from which a node reports ERROR (WARN below)
HEARTBEAT_S = 1.0  # s wall without a tick-driven message after which heartbeat() publishes one
HEARTBEAT_NOTE = f" (no sim tick for {HEARTBEAT_S} s wall)"  # appended to a heartbeat's message
DEFAULT_PERIOD_TICKS = 100  # 0.1 s of sim time (10 Hz)


def level_of(errors: dict[str, bool], warnings: dict[str, bool]) -> tuple[bytes, str]:
    """(level, message): ERROR naming the true `errors`, else WARN naming the true `warnings`, else
    (OK, "ok")."""
    bad = [k for k, v in errors.items() if v]
    if bad:
        return ERROR, ", ".join(bad)
    degraded = [k for k, v in warnings.items() if v]
    if degraded:
        return WARN, ", ".join(degraded)
    return OK, "ok"


def diagnostic_array(name: str, stamp_tick: int, level: bool | bytes, message: str, values: dict,
                     hardware_id: str = "biped") -> DiagnosticArray:
    """A DiagnosticArray stamped at tick `stamp_tick` with one status `name`: `level` OK/WARN/ERROR (a bool:
    True = OK, False = WARN), `message`, and `values` as key/value strings (str(v); booleans as
    "true"/"false")."""
    arr = DiagnosticArray()
    tick_to_stamp(stamp_tick, arr.header.stamp)
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = hardware_id
    if isinstance(level, bool):
        level = OK if level else WARN
    st.level = level
    st.message = message
    st.values = [KeyValue(key=str(k), value=_value_text(v)) for k, v in values.items()]
    arr.status = [st]
    return arr


def _value_text(v: Any) -> str:
    return str(v).lower() if isinstance(v, bool) else str(v)


Status = tuple[bytes, str, dict[str, Any]]  # (level: OK, WARN or ERROR, message, values)


class DiagnosticsPublisher:
    """A node's /diagnostics: `status()` -> (level, message, values) is asked only when a message goes out.

    `on_tick(k)`: call for every tick the node processes; publishes at the first tick of each window of
    `period_ticks`. `heartbeat()`: call from a steady wall timer; publishes when no message went out for
    HEARTBEAT_S of wall time. `publish(k)`: now (e.g. at the end of a run)."""

    def __init__(self, publisher: Any, name: str, status: Callable[[], Status],
                 period_ticks: int = DEFAULT_PERIOD_TICKS, hardware_id: str = "biped") -> None:
        self.publisher = publisher
        self.name = name
        self.status = status
        self.hardware_id = hardware_id
        self.schedule = TickSchedule(period_ticks)
        self.last_tick = 0
        self.published = 0
        self._last_wall = time.monotonic()

    def on_tick(self, tick: int) -> None:
        self.last_tick = max(self.last_tick, int(tick))
        if self.schedule.due(tick):
            self.publish(tick)

    def heartbeat(self) -> None:
        if time.monotonic() - self._last_wall >= HEARTBEAT_S:
            self.publish(self.last_tick, HEARTBEAT_NOTE)

    def publish(self, tick: int, note: str = "") -> None:
        level, message, values = self.status()
        message += note
        self.publisher.publish(diagnostic_array(self.name, max(int(tick), 0), level, message, values,
                                                self.hardware_id))
        self.published += 1
        self._last_wall = time.monotonic()
