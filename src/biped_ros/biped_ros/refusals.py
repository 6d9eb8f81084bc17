"""Refused messages of a node: counted per topic and cause, logged once per cause with throttling, reported
in /diagnostics; and the last-resort guard around every subscription callback.

    self.refusals = RefusalCounter(self.get_logger())
    fast_subscription(self, Imu, "/imu", self.refusals.guard("/imu", self.on_imu), CONTROL_QOS, raw=True)
    ...
    checked = read_imu(raw)                      # biped_core.cdr; then biped_mpc.inputs.check_imu
    if self.refusals.refused(checked, "/imu"):   # a biped_core.validate.Refusal: counted, logged
        return                                   # nothing changes: the last valid value stays
    ...
    values.update(self.refusals.values())        # into the node's /diagnostics status

A guarded callback that raises (anything but the exceptions passed through, e.g. the sim's own stop) is a
refusal of cause "exception" on its topic (and `on_exception` runs, e.g. the low level's safe mode): the node
logs it with its traceback's last line and carries on, it never dies of one message.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from biped_core.validate import Refusal

if TYPE_CHECKING:  # typing_extensions only for the type checker (Python 3.13's typing.TypeIs)
    from typing_extensions import TypeIs

LOG_PERIOD_S = 5.0  # s wall between two log lines of the same topic and cause


class RefusalCounter:
    """Counts of refused messages per (topic, cause), with throttled logging (`log_period` s wall)."""

    def __init__(self, logger: Any, log_period: float = LOG_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.logger = logger
        self.log_period = float(log_period)
        self.clock = clock
        self.counts: dict[tuple[str, str], int] = {}
        self._last_log: dict[tuple[str, str], float] = {}
        self._unlogged: dict[tuple[str, str], int] = {}

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def refuse(self, topic: str, refusal: Refusal) -> None:
        """Count `refusal` on `topic`; log it if this (topic, cause) has not been logged for log_period s."""
        key = (topic, refusal.cause)
        self.counts[key] = self.counts.get(key, 0) + 1
        now = self.clock()
        last = self._last_log.get(key)
        if last is not None and now - last < self.log_period:
            self._unlogged[key] = self._unlogged.get(key, 0) + 1
            return
        self._last_log[key] = now
        more = self._unlogged.pop(key, 0)
        since = f" (+{more} more since the last line)" if more else ""
        self.logger.warning(f"refused a {topic} message [{refusal.cause}]: {refusal.detail}{since}; "
                            f"refused on {topic} so far: {self.counts[key]} ({refusal.cause})")

    def refused(self, result: object, topic: str) -> TypeIs[Refusal]:
        """True (and counted on `topic`) if `result` is a Refusal: the caller then drops the message. A
        type guard: after `if refused(x, topic): return`, x is no longer a Refusal for the type checker."""
        if isinstance(result, Refusal):
            self.refuse(topic, result)
            return True
        return False

    def check_finite(self, topic: str, *arrays: Any) -> bool:
        """Publisher check: True if every value of `arrays` is finite; else a non_finite refusal on the
        outgoing `topic` (counted, logged) and False: the caller must not publish them."""
        try:  # one flattened copy, one check: ~2 us for the sim's ten state arrays instead of ~18 one by one
            good = bool(np.isfinite(np.concatenate(arrays, axis=None)).all()) if arrays else True
        except (TypeError, ValueError, OverflowError):
            good = False
        if not good:
            self.refuse(topic, Refusal("non_finite", "outgoing data not finite: not published"))
        return good

    def values(self) -> dict[str, int]:
        """/diagnostics key/values: refused_total, and `refused <topic> <cause>` per pair seen."""
        out = {"refused_total": self.total}
        for (topic, cause), n in sorted(self.counts.items()):
            out[f"refused {topic} {cause}"] = n
        return out

    def guard(self, topic: str, callback: Callable[[Any], Any],
              on_exception: Callable[[], Any] | None = None,
              passthrough: tuple[type[BaseException], ...] = ()) -> Callable[[Any], Any]:
        """`callback` wrapped so that an exception in it (other than `passthrough` ones) is an
        "exception" refusal on `topic` (logged with where it happened), followed by `on_exception()`."""

        def guarded(msg: Any) -> Any:
            try:
                return callback(msg)
            except passthrough:
                raise
            except Exception as e:  # noqa: BLE001 (the last resort: one message never kills a node)
                where = traceback.extract_tb(e.__traceback__)[-1]
                self.refuse(topic, Refusal("exception", f"{type(e).__name__}: {str(e)[:200]} "
                                           f"({where.filename.rsplit('/', 1)[-1]}:{where.lineno})"))
                if on_exception is not None:
                    on_exception()
                return None

        guarded.__name__ = getattr(callback, "__name__", "guarded")
        return guarded


def take_failed(node: Any, topic: str, error: Exception) -> None:
    """A message of `topic` could not be taken (deserialized): a "cdr" refusal of `node.refusals` (a
    RefusalCounter) if the node has one, else a throttled error log line."""
    counter = getattr(node, "refusals", None)
    refusal = Refusal("cdr", f"cannot take the message: {type(error).__name__}: {str(error)[:200]}")
    if isinstance(counter, RefusalCounter):
        counter.refuse(topic, refusal)
    else:
        node.get_logger().error(f"{topic}: {refusal.detail}", throttle_duration_sec=5.0)
