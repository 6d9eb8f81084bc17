"""biped_mpc.delay: the prediction over the solve delay and the delay/rate estimates, exact values."""

from __future__ import annotations

import numpy as np
import pytest
from biped_mpc.delay import DelayEstimate, SimRate, predict_estimate
from biped_mpc.state import BodyEstimate, quat_to_rot, rot_to_rpy

MASS = 11.84


def _est(v=(0.5, 0.0, 0.0), w=(0.0, 0.0, 0.0)) -> BodyEstimate:
    return BodyEstimate(tick=300, position=np.array([1.0, 0.0, 0.5]), quat=np.array([1.0, 0.0, 0.0, 0.0]),
                        linear_velocity=np.array(v), angular_velocity=np.array(w), q=np.zeros(10),
                        dq=np.arange(10.0))


def test_no_delay_is_the_estimate_itself() -> None:
    e = _est()
    assert predict_estimate(e, 0.0, None, np.zeros(2, bool), MASS) is e


def test_flight_falls_with_gravity_and_coasts() -> None:
    p = predict_estimate(_est(), 0.004, None, np.zeros(2, bool), MASS)
    expected = [1.0 + 0.5 * 0.004, 0.0, 0.5 - 0.5 * 9.81 * 0.004 ** 2]
    np.testing.assert_allclose(p.position, expected, atol=1e-15)
    np.testing.assert_allclose(p.linear_velocity, [0.5, 0.0, -9.81 * 0.004], atol=1e-15)
    np.testing.assert_allclose(p.q, np.arange(10.0) * 0.004)
    assert p.tick == 300


def test_stance_forces_that_carry_the_weight_leave_the_velocity() -> None:
    wrenches = np.zeros((2, 6))
    wrenches[:, 2] = MASS * 9.81 / 2  # two feet, half the weight each
    wrenches[1, 0] = 100.0  # a foot not in contact does not push
    p = predict_estimate(_est(), 0.005, wrenches, np.array([True, True]), MASS)
    assert p.linear_velocity[2] == pytest.approx(0.0, abs=1e-12)
    p = predict_estimate(_est(), 0.005, wrenches, np.array([True, False]), MASS)
    assert p.linear_velocity[2] == pytest.approx(-9.81 / 2 * 0.005)
    assert p.linear_velocity[0] == 0.5


def test_orientation_turns_by_omega_d() -> None:
    p = predict_estimate(_est(w=(0.0, 0.0, 2.0)), 0.01, None, np.zeros(2, bool), MASS)
    assert rot_to_rpy(quat_to_rot(p.quat))[2] == pytest.approx(0.02, abs=1e-12)
    assert np.linalg.norm(p.quat) == pytest.approx(1.0)


def test_delay_estimate_mean_transport_and_clip() -> None:
    d = DelayEstimate(weight=0.5, transport=0.001, max_delay=0.01)
    assert d.expected == 0.0  # nothing measured yet
    d.add(0.002)
    assert d.expected == pytest.approx(0.003)
    d.add(0.004)
    assert d.expected == pytest.approx(0.004)  # (0.002 + 0.004) / 2 + 0.001
    d.add(1.0)
    assert d.expected == 0.01
    d.add(-5.0)  # a clock step backwards counts as 0
    assert d.mean == pytest.approx(0.5 * (0.5 * 0.003 + 0.5) + 0.0)


def test_sim_rate_from_ticks_and_wall_time() -> None:
    r = SimRate(weight=1.0)
    assert r.rate == 1.0
    r.add(0, 10.0)
    r.add(30, 10.06)  # 30 ms of sim time in 60 ms of wall time
    assert r.rate == pytest.approx(0.5)
    r.add(30, 10.1)  # no progress: ignored
    assert r.rate == pytest.approx(0.5)
