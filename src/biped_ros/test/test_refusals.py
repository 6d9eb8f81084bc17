"""biped_ros.refusals: counting per topic and cause, throttled logging, the callback guard, the publisher
check (no DDS traffic; the logger is a list)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from biped_core.validate import Refusal
from biped_ros.refusals import RefusalCounter


class _Log:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def warning(self, text: str) -> None:
        self.lines.append(text)


def _counter(now: list[float]) -> tuple[RefusalCounter, _Log]:
    log = _Log()
    return RefusalCounter(log, log_period=5.0, clock=lambda: now[0]), log


def test_counts_per_topic_and_cause_logged_once_per_period() -> None:
    now = [0.0]
    c, log = _counter(now)
    for _ in range(3):
        c.refuse("/imu", Refusal("non_finite", "orientation: nan"))
    c.refuse("/imu", Refusal("length", "x"))
    c.refuse("/gait_state", Refusal("length", "x"))
    assert len(log.lines) == 3  # one per (topic, cause)
    now[0] = 5.1
    c.refuse("/imu", Refusal("non_finite", "again"))
    assert len(log.lines) == 4 and "+2 more" in log.lines[-1]
    assert c.values() == {"refused_total": 6, "refused /gait_state length": 1, "refused /imu length": 1,
                          "refused /imu non_finite": 4}
    assert c.refused(Refusal("cdr", "short"), "/imu") and not c.refused((1.0, 2.0), "/imu")


def test_guard_turns_an_exception_into_a_counted_refusal() -> None:
    c, log = _counter([0.0])
    safe: list[bool] = []

    def boom(msg: object) -> None:
        raise ValueError("could not broadcast input array from shape (1000,) into shape (10,)")

    g = c.guard("/state_estimate", boom, on_exception=lambda: safe.append(True))
    assert g(object()) is None
    assert c.counts == {("/state_estimate", "exception"): 1} and safe == [True]
    assert "ValueError" in log.lines[0] and "test_refusals.py" in log.lines[0]
    assert c.guard("/x", lambda m: m * 2)(21) == 42

    class Stop(Exception):
        pass

    def stop(msg: object) -> None:
        raise Stop()

    with pytest.raises(Stop):
        c.guard("/x", stop, passthrough=(Stop,))(None)


def test_publisher_check() -> None:
    c, _ = _counter([0.0])
    assert c.check_finite("/joint_command", [1.0, 2.0], [[0.0]])
    assert not c.check_finite("/joint_command", [1.0, math.nan])
    assert not c.check_finite("/joint_command", ["x"])
    # arrays of several shapes and kinds at once (the sim's state): any non-finite element anywhere refuses
    q, quat = np.zeros(10), np.eye(2)
    assert c.check_finite("/joint_states", q, quat, np.arange(3), 0.5)
    quat[1, 0] = -math.inf
    assert not c.check_finite("/joint_states", q, quat, np.arange(3), 0.5)
    assert not c.check_finite("/joint_states", q, math.nan)
    assert c.counts == {("/joint_command", "non_finite"): 2, ("/joint_states", "non_finite"): 2}
