"""biped_core.ticks: the tick <-> seconds <-> stamp conversions."""

from __future__ import annotations

import pytest
from biped_core.ticks import (
    ns_to_tick,
    period_ticks,
    sec_nanosec_to_tick,
    seconds_to_tick,
    tick_to_ns,
    tick_to_sec_nanosec,
    tick_to_seconds,
)


@pytest.mark.parametrize("tick", [0, 1, 29, 30, 999, 1000, 1001, 123_456, 10**9])
def test_stamp_round_trip(tick: int) -> None:
    sec, nsec = tick_to_sec_nanosec(tick)
    assert 0 <= nsec < 1_000_000_000 and nsec % 1_000_000 == 0
    assert sec_nanosec_to_tick(sec, nsec) == tick
    assert ns_to_tick(tick_to_ns(tick)) == tick
    assert tick_to_ns(tick) == sec * 1_000_000_000 + nsec
    assert seconds_to_tick(tick_to_seconds(tick)) == tick


def test_seconds_are_tick_times_1e_3_exactly() -> None:
    # k * 1e-3 and k / 1000 differ for some k; the cores are given k * 1e-3
    differing = [k for k in range(3000) if k * 1e-3 != k / 1000]
    assert differing, "the distinction this test guards would be vacuous"
    assert all(tick_to_seconds(k) == k * 1e-3 for k in differing)


def test_stamp_between_ticks_gives_the_tick_before() -> None:
    assert sec_nanosec_to_tick(2, 1_999_999) == 2001
    assert ns_to_tick(2_001_999_999) == 2001


def test_period_ticks() -> None:
    assert period_ticks(0.03) == 30
    assert period_ticks(0.001) == 1
    for bad in (0.0305, 0.0, -0.03, 0.0004):
        with pytest.raises(ValueError, match="integer multiple"):
            period_ticks(bad)


def test_tick_schedule_once_per_window() -> None:
    from biped_core.ticks import TickSchedule

    s = TickSchedule(100)
    seen = [k for k in [0, 0, 1, 99, 100, 100, 150, 230, 260, 300, 1000] if s.due(k)]
    assert seen == [0, 100, 230, 300, 1000]  # the first tick of each window, a repeated tick once
    every_30th = TickSchedule(100)
    assert [k for k in range(0, 400, 30) if every_30th.due(k)] == [0, 120, 210, 300]
    with pytest.raises(ValueError, match="at least 1 tick"):
        TickSchedule(0)
