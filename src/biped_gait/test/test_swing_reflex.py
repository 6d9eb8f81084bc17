"""The stumble reflex of a blind swing (biped_gait.swing_reflex)."""

import numpy as np
import pytest
from biped_gait.swing_reflex import SwingReflexConfig, reflex_lift, travel_lag

P0 = np.array([0.0, 0.1, 0.02])
P1 = np.array([0.4, 0.1, 0.02])


def test_travel_lag_is_along_the_direction_of_travel():
    assert travel_lag(P0, P1, np.array([0.2, 0.1, 0.1]), np.array([0.15, 0.3, 0.0])) == pytest.approx(0.05)
    assert travel_lag(P1, P0, np.array([0.2, 0.1, 0.1]), np.array([0.15, 0.1, 0.1])) == pytest.approx(-0.05)
    assert travel_lag(P0, P0, np.array([0.2, 0.1, 0.1]), P0) == 0.0  # no horizontal motion: no lag


def test_off_with_zero_gain():
    assert reflex_lift(0.0, 1.0, 0.2, 0.38, SwingReflexConfig(gain=0.0)) == (0.0, 0.0)


def test_lift_grows_with_lag_latches_and_fades_over_the_descent():
    cfg = SwingReflexConfig(gain=0.5, lag_threshold=0.06, lift_max=0.05)
    assert reflex_lift(0.0, 0.05, 0.1, 0.38, cfg) == (0.0, 0.0)  # a free swing's lag: nothing
    latched, lift = reflex_lift(0.0, 0.10, 0.2, 0.38, cfg)
    assert latched == pytest.approx(0.02) and lift == pytest.approx(0.02)
    latched, lift = reflex_lift(latched, 0.0, 0.3, 0.38, cfg)  # the foot caught up: the lift stays
    assert lift == pytest.approx(0.02)
    assert reflex_lift(0.0, 1.0, 0.2, 0.38, cfg)[1] == pytest.approx(0.05)  # clamped
    # over the descent the lift fades monotonically to 0 at touch-down, and no longer grows
    lifts = [reflex_lift(0.02, 0.5, s, 0.38, cfg)[1] for s in np.linspace(0.38, 1.0, 50)]
    assert lifts[0] == pytest.approx(0.02) and lifts[-1] == pytest.approx(0.0, abs=1e-15)
    assert np.all(np.diff(lifts) <= 1e-15)
    with pytest.raises(ValueError):
        SwingReflexConfig(gain=-1.0)

