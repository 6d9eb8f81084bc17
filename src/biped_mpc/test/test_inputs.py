"""biped_mpc.inputs and the ros_io conversions built on them: any message field values give either finite data
within InputBounds or a Refusal, never an exception (hypothesis); valid messages convert exactly as before."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from biped_core.validate import CAUSES, Refusal
from biped_mpc.inputs import (
    BOUNDS,
    InputBounds,
    check_estimate,
    check_foot_wrenches,
    check_gait_state,
    check_imu,
    check_joint_states,
    check_odometry,
    plan_is_finite,
    plan_of,
)
from biped_mpc.kinematics import BipedKinematics
from hypothesis import given, settings
from hypothesis import strategies as st

NAMES = BipedKinematics().joint_names
ODD = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                st.sampled_from([0.0, -0.0, 1e300, -1e300, math.nan, math.inf, -math.inf]))
ARR = st.one_of(st.lists(ODD, max_size=12), st.lists(ODD, min_size=999, max_size=1001),
                st.sampled_from([[0.0] * 2, [0.0] * 3, [1.0, 0.0, 0.0, 0.0], [0.0] * 10]))
NAME_LISTS = st.one_of(st.just(NAMES), st.just(NAMES[:9]), st.just(NAMES + NAMES[:1]),
                       st.just(list(reversed(NAMES))), st.lists(st.text(max_size=300), max_size=11))
TICKS = st.one_of(st.integers(min_value=-5, max_value=2**64), st.sampled_from([0, 1, 30, 10**10, 2**63]))


def _finite_within(a: np.ndarray, bound: float) -> bool:
    return bool(np.all(np.isfinite(a)) and np.all(np.abs(a) <= bound))


def _refusal_ok(r: object) -> bool:
    return isinstance(r, Refusal) and r.cause in CAUSES


@settings(max_examples=150, deadline=None)
@given(TICKS, ARR, ARR, ARR, ARR, NAME_LISTS, ARR, ARR, st.lists(st.booleans(), max_size=3),
       st.sampled_from(["kf", "ground_truth", "", "x" * 1000]), st.integers(min_value=-1, max_value=10**6))
def test_check_estimate_is_total(k, p, q, v, w, names, jq, jdq, fc, source, latest) -> None:
    r = check_estimate(k, p, q, v, w, names, jq, jdq, fc, source, NAMES, latest=latest)
    if isinstance(r, Refusal):
        assert _refusal_ok(r)
        return
    b = BOUNDS
    assert r.is_finite() and r.q.shape == (10,) and r.foot_contact.shape == (2,)
    assert _finite_within(r.position, b.position_m) and _finite_within(r.dq, b.joint_velocity_radps)
    assert abs(np.linalg.norm(r.quat) - 1.0) <= b.quat_tol
    assert latest < 0 or r.tick <= latest + b.max_tick_lead


@given(NAME_LISTS, ARR, ARR)
def test_check_joint_states_is_total(names, q, dq) -> None:
    r = check_joint_states(names, q, dq, NAMES)
    assert _refusal_ok(r) or (r[0].shape == (10,) and _finite_within(r[1], BOUNDS.joint_velocity_radps))


@given(ARR, ARR, ARR)
def test_check_imu_is_total(q, gyro, accel) -> None:
    r = check_imu(q, gyro, accel)
    assert _refusal_ok(r) or (_finite_within(r[2], BOUNDS.accel_mps2) and r[0].shape == (4,))


@given(ARR, ARR, ARR, ARR)
def test_check_odometry_is_total(p, q, v, w) -> None:
    r = check_odometry(p, q, v, w)
    assert _refusal_ok(r) or all(np.all(np.isfinite(a)) for a in r)


@given(TICKS, st.lists(ARR, max_size=3), st.lists(ARR, max_size=3), st.lists(st.booleans(), max_size=3),
       ARR, st.booleans())
def test_check_foot_wrenches_is_total(k, forces, moments, contact, yaw, valid) -> None:
    r = check_foot_wrenches(k, forces, moments, contact, yaw, valid)
    assert _refusal_ok(r) or (r.wrenches.shape == (2, 6)
                              and _finite_within(r.wrenches[:, :3], BOUNDS.force_n))


@settings(max_examples=150, deadline=None)
@given(TICKS, st.sampled_from(["walk", "stand", "moonwalk", "", "walk" * 100]), ODD, ODD, ARR, ARR,
       st.lists(ARR, max_size=3), ARR, ODD,
       st.one_of(st.lists(st.integers(0, 255), max_size=25), st.just([1] * 11), st.just([1] * 20)))
def test_check_gait_state_is_total(k, gait, phase, cycle, ss, sd, td, ty, apex, hc) -> None:
    r = check_gait_state(k, gait, phase, cycle, ss, sd, td, ty, apex, hc)
    if isinstance(r, Refusal):
        assert _refusal_ok(r)
        return
    plan = plan_of(None, r)
    assert plan_is_finite(plan) and plan.horizon_contact.shape[1] == 2 and np.all(plan.swing_duration >= 0)


def test_known_crashes_are_refusals() -> None:
    """The issue's crashes: a /state_estimate of 0, 9 or 1000 joints, a /gait_state of 11 horizon
    entries, 1e300 forces, a NaN IMU, a zero (-0.0) quaternion."""
    good = dict(msg_tick=30, position=[0, 0, 0.8], quat=[1, 0, 0, 0], linear_velocity=[0, 0, 0],
                angular_velocity=[0, 0, 0], names=NAMES, q=[0.0] * 10, dq=[0.0] * 10,
                foot_contact=[True, True], source="kf", model_names=NAMES)
    assert not isinstance(check_estimate(**good), Refusal)
    for n in (0, 9, 1000):
        assert check_estimate(**{**good, "q": [0.0] * n}).cause == "length"
    assert check_estimate(**{**good, "names": NAMES[:9]}).cause == "names"
    assert check_estimate(**{**good, "position": [1e300, 0, 0]}).cause == "magnitude"
    assert check_estimate(**{**good, "quat": [-0.0] * 4}).cause == "magnitude"
    assert check_estimate(**good).foot_switch is None  # no switches
    assert check_estimate(**good, foot_switch=[True, False]).foot_switch.tolist() == [True, False]
    assert check_estimate(**good, foot_switch=[True]).cause == "length"
    gait = dict(msg_tick=30, gait="walk", phase=0.1, cycle_time=0.3, swing_start=[0.0, 0.15],
                swing_duration=[0.15, 0.15], touchdown=[[0, 0.1, 0], [0, -0.1, 0]], touchdown_yaw=[0, 0],
                apex_height=0.05, horizon_contact=[1] * 20)
    assert not isinstance(check_gait_state(**gait), Refusal)
    assert check_gait_state(**{**gait, "horizon_contact": [1] * 11}).cause == "length"
    assert check_gait_state(**{**gait, "gait": "moonwalk"}).cause == "value"
    f = [[0, 0, 1e300], [0, 0, 100]]
    assert check_foot_wrenches(30, f, [[0] * 3] * 2, [True, True], [0, 0], True).cause == "magnitude"
    assert check_imu([math.nan, 0, 0, 0], [0] * 3, [0] * 3).cause == "non_finite"
    assert check_imu([1, 0, 0, 0], [math.inf, 0, 0], [0] * 3).cause == "non_finite"


def test_bounds_are_checked() -> None:
    with pytest.raises(ValueError):
        InputBounds(force_n=0.0)
    assert BOUNDS.force_n > 1000.0 and BOUNDS.joint_effort_nm > 100.0  # far above a valid run


def test_a_leg_that_never_swings_is_finite_on_the_wire() -> None:
    """Gait stand: the core's swing start is +inf with duration 0; the plan counts as finite and its
    GaitState (ros_io) carries 0.0 there, which passes check_gait_state."""
    from biped_mpc.ros_io import gait_half, plan_to_msgs
    from biped_mpc.state import Plan

    from biped_msgs.msg import FootWrenches, GaitState

    plan = Plan(tick=0, wrenches=np.zeros((2, 6)), mpc_contact=np.ones(2, bool), valid=True, gait="stand",
                phase=0.0, swing_start=np.array([math.inf, math.inf]), swing_duration=np.zeros(2),
                touchdown=np.zeros((2, 3)), touchdown_yaw=np.zeros(2), apex_height=0.05)
    assert plan_is_finite(plan)
    _, gs = plan_to_msgs(plan, 3, FootWrenches(), GaitState())
    assert list(gs.swing_start) == [0.0, 0.0]
    assert not isinstance(gait_half(gs), Refusal)
    assert not plan_is_finite(dataclasses.replace(plan, swing_duration=np.array([0.1, 0.0])))
