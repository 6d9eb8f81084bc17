"""biped_sim.pacing: the realtime sim's ticks due per timer callback (pure, wall times given)."""

import pytest
from biped_sim.pacing import RealtimePacer


def test_nothing_is_due_before_the_start_then_one_tick_per_ms() -> None:
    p = RealtimePacer(1.0, 1)
    assert p.due(5.0, 0) == 0
    p.start(10.0)
    assert p.due(10.0005, 0) == 0
    assert p.due(10.0011, 0) == 1
    assert (p.late_ticks, p.slipped_ticks) == (0, 0)


def test_a_late_sim_slips_instead_of_stepping_a_backlog() -> None:
    """max_catch_up 1: 10 ms late, one tick now, 9 given up; the pace then goes on from there (no burst
    later either)."""
    p = RealtimePacer(1.0, 1)
    p.start(0.0)
    assert p.due(0.0105, 0) == 1
    assert (p.late_ticks, p.slipped_ticks) == (0, 9)
    assert p.due(0.0106, 1) == 0  # the 9 are not asked for again
    assert p.due(0.0116, 1) == 1


def test_catch_up_in_bursts_up_to_the_limit() -> None:
    p = RealtimePacer(1.0, 5)
    p.start(0.0)
    assert p.due(0.0035, 0) == 3  # 3 behind: all made up, 2 of them late
    assert (p.late_ticks, p.slipped_ticks) == (2, 0)
    assert p.due(0.0205, 3) == 5  # 17 behind: 5 now, 12 given up
    assert (p.late_ticks, p.slipped_ticks) == (6, 12)


def test_a_slowed_down_realtime_paces_at_its_factor() -> None:
    p = RealtimePacer(0.25, 1)
    p.start(0.0)
    assert p.due(0.0039, 0) == 0  # one tick per 4 ms of wall time
    assert p.due(0.0041, 0) == 1


@pytest.mark.parametrize(("rtf", "catch_up"), [(0.0, 1), (1.5, 1), (1.0, 0), (1.0, 51)])
def test_bad_settings_are_refused(rtf: float, catch_up: int) -> None:
    with pytest.raises(ValueError):
        RealtimePacer(rtf, catch_up)
