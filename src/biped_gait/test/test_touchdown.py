"""The early touch-down of a blind swing (biped_gait.touchdown)."""

import pytest
from biped_gait.touchdown import EarlyTouchdownConfig, touched_early

CFG = EarlyTouchdownConfig(height=0.015, max_speed=0.1, min_phase=0.5)


def test_off_by_default():
    assert not EarlyTouchdownConfig().enabled
    assert not touched_early(0.8, 0.10, 0.0, 0.0, -1.0, EarlyTouchdownConfig())


def test_a_stopped_foot_above_its_descending_curve_has_touched_down():
    assert touched_early(0.8, 0.05, 0.0, 0.03, -0.8, CFG)
    assert not touched_early(0.8, 0.04, 0.0, 0.03, -0.8, CFG)  # within the curve's tracking lag
    assert not touched_early(0.8, 0.05, -0.5, 0.03, -0.8, CFG)  # still descending: a lagging free foot
    assert not touched_early(0.8, 0.05, 0.0, 0.03, 0.0, CFG)  # the curve has ended (or holds)
    assert not touched_early(0.3, 0.05, 0.0, 0.03, -0.8, CFG)  # the rise: the stumble reflex's business


def test_config_rejects_bad_values():
    with pytest.raises(ValueError):
        EarlyTouchdownConfig(height=-0.01)
    with pytest.raises(ValueError):
        EarlyTouchdownConfig(min_phase=1.5)
