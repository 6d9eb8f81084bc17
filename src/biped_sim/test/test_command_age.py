"""The applied command's age histogram."""

from __future__ import annotations

from biped_sim.command_age import MAX_TRACKED_AGE, CommandAgeHistogram, CommandAgeSummary


def test_percentiles_max_and_share_within_two_ticks() -> None:
    h = CommandAgeHistogram()
    for _ in range(97):
        h.add(1)
    h.add(2)
    h.add(3)
    h.add(5000)  # beyond the tracked range: counted in the last bin, max still exact
    assert h.summary() == CommandAgeSummary(steps=100, p50=1, p99=3, max=5000, within_2=0.98)
    assert h.counts[MAX_TRACKED_AGE] == 1


def test_lockstep_is_all_zero_and_empty_is_neutral() -> None:
    assert CommandAgeHistogram().summary() == CommandAgeSummary(0, 0, 0, 0, 1.0)
    h = CommandAgeHistogram()
    for _ in range(10):
        h.add(0)
    h.add(-3)  # a command newer than the step (cannot happen): clamped
    assert h.summary() == CommandAgeSummary(11, 0, 0, 0, 1.0)
