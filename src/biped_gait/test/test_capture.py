"""biped_gait.capture: the capture-point lateral placement and the crossing limits."""

import math

import pytest
from biped_gait.capture import capture_correction, capture_target, correction_crossing_limit, crossing_limit

H, T, W = 0.5, 0.15, 0.09  # m CoM height, s stance, m between the feet
OMEGA = math.sqrt(9.81 / H)


def test_the_periodic_walk_lands_each_foot_where_it_was():
    """Feet at +-W/2, xi d = W / (1 + e^(omega T)) inside the stance foot at its touch-down: at the end of
    that stance the capture target of the other foot is the mirror foot position."""
    d = W / (1 + math.exp(OMEGA * T))
    left, right = W / 2, -W / 2
    xi0 = left - d  # just landed on the left foot, xi d inside it (towards -y)
    # a CoM state with that xi: any split of y and v, e.g. at rest
    target = capture_target(left, xi0, 0.0, T, +1.0, W, T, H)  # the right foot lands at the stance's end
    assert target == pytest.approx(right, abs=1e-12)
    target_left = capture_target(right, right + d, 0.0, T, -1.0, W, T, H)
    assert target_left == pytest.approx(left, abs=1e-12)


def test_the_capture_target_follows_the_pendulum_not_a_straight_line():
    """0.76 m/s sideways (90 N for 0.1 s): xi - p grows by e^(omega lead) before the touch-down."""
    now = capture_target(0.0, 0.0, -0.76, 0.0, -1.0, W, T, H)
    later = capture_target(0.0, 0.0, -0.76, 0.1, -1.0, W, T, H)
    assert now == pytest.approx(-0.76 / OMEGA + W / (1 + math.exp(OMEGA * T)))
    assert later - W / (1 + math.exp(OMEGA * T)) == pytest.approx(-0.76 / OMEGA * math.exp(OMEGA * 0.1))


def test_the_correction_is_the_gap_beyond_the_deadband_times_the_gain():
    assert capture_correction(0.1, 0.3, 1.0, 0.0) == pytest.approx(0.2)
    assert capture_correction(0.1, 0.3, 0.5, 0.05) == pytest.approx(0.075)
    assert capture_correction(0.1, -0.3, 1.0, 0.05) == pytest.approx(-0.35)
    assert capture_correction(0.1, 0.12, 1.0, 0.05) == 0.0


def test_crossing_limits_keep_a_foot_on_its_own_side():
    # right foot (inside +1) next to a left stance foot at y = 0.04
    assert crossing_limit(0.3, 0.04, +1.0, 0.03) == pytest.approx(0.01)
    assert crossing_limit(-0.2, 0.04, +1.0, 0.03) == -0.2
    assert crossing_limit(-0.3, -0.04, -1.0, 0.03) == pytest.approx(-0.01)
    # the correction alone is limited; eq. (29)'s own crossing is kept
    assert correction_crossing_limit(0.3, 0.0, 0.04, +1.0, 0.03) == pytest.approx(0.01)
    assert correction_crossing_limit(0.3, 0.1, 0.04, +1.0, 0.03) == pytest.approx(0.1)
    assert correction_crossing_limit(-0.3, -0.1, -0.04, -1.0, 0.03) == pytest.approx(-0.1)
    assert correction_crossing_limit(-0.5, -0.2, 0.04, +1.0, 0.03) == -0.5
