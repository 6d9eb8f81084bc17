"""The stance moment gate of a blind foot (biped_mpc.foot_hold) and its use in the low level."""

import numpy as np
import pytest
from biped_mpc.foot_hold import FootHoldConfig, hold_moment, rest_share, sole_pitch

CFG = FootHoldConfig(tilt=0.05, tilt_span=0.1, speed=0.3, speed_span=0.3, spin=3.0, spin_span=3.0,
                     kp=15.0, kd=0.5)
ZERO = np.zeros(3)


def pitched(theta: float, yaw: float = 0.0) -> np.ndarray:
    """Foot rotation R_z(yaw) R_y(theta) (theta > 0: toe down)."""
    c, s, cy, sy = np.cos(theta), np.sin(theta), np.cos(yaw), np.sin(yaw)
    ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry


def test_sole_pitch_and_axis():
    pitch, lateral = sole_pitch(pitched(0.2, np.pi / 2))
    assert pitch == pytest.approx(0.2)
    np.testing.assert_allclose(lateral, [-1.0, 0.0, 0.0], atol=1e-12)


def test_off_by_default_and_full_share_at_rest():
    assert not FootHoldConfig().enabled
    assert rest_share(pitched(0.5), np.ones(3), np.ones(3) * 10, FootHoldConfig()) == 1.0
    assert rest_share(pitched(0.04), np.array([0.2, 0.0, 0.0]), np.array([0.0, 0.0, 2.0]), CFG) == 1.0


def test_share_fades_with_tilt_speed_and_spin():
    assert rest_share(pitched(0.10), ZERO, ZERO, CFG) == pytest.approx(0.5)
    assert rest_share(pitched(-0.10), ZERO, ZERO, CFG) == pytest.approx(0.5)
    assert rest_share(pitched(0.2), ZERO, ZERO, CFG) == 0.0
    assert rest_share(np.eye(3), np.array([0.0, 0.0, -0.45]), ZERO, CFG) == pytest.approx(0.5)
    assert rest_share(np.eye(3), ZERO, np.array([0.0, 0.0, 4.5]), CFG) == pytest.approx(0.5)
    # a roll rate (about the foot's x axis, the line foot's own direction) is not a spin
    assert rest_share(np.eye(3), ZERO, np.array([20.0, 0.0, 0.0]), CFG) == 1.0
    assert rest_share(pitched(0.10), np.array([0.45, 0.0, 0.0]), ZERO, CFG) == pytest.approx(0.25)


def test_hold_levels_the_sole_and_damps_its_yaw():
    m = hold_moment(pitched(0.1), ZERO, CFG)  # toe down: the moment turns it toe up (about -y)
    np.testing.assert_allclose(m, [0.0, -1.5, 0.0], atol=1e-12)
    m = hold_moment(np.eye(3), np.array([1.0, 2.0, 4.0]), CFG)  # no roll damping, pitch and yaw damped
    np.testing.assert_allclose(m, [0.0, -1.0, -2.0], atol=1e-12)


def test_config_rejects_negative_or_empty_ramps():
    with pytest.raises(ValueError):
        FootHoldConfig(tilt=-0.1)
    with pytest.raises(ValueError):
        FootHoldConfig(speed_span=0.0)
