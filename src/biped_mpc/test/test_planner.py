"""The planner: the reference (where the CoM is asked to be), the touch-down targets, the horizon's feet."""

import dataclasses

import numpy as np
import pytest
from biped_gait.swing import FootPlacementConfig
from biped_mpc.kinematics import LEGS, BipedKinematics
from biped_mpc.planner import (
    LocomotionPlanner,
    PlannerConfig,
    clamped_integral,
    desired_position,
    desired_yaw,
    horizon_feet,
    reference_trajectory,
    touchdown_targets,
)
from biped_mpc.state import BodyEstimate

from biped_sim import robot_model


@pytest.fixture(scope="module")
def home_estimate():
    model, data, r = robot_model.load()
    rot = data.xmat[r.trunk_id].reshape(3, 3)
    return BodyEstimate(0, data.qpos[r.root_pos].copy(), data.qpos[r.root_quat].copy(),
                        data.qvel[r.root_linvel].copy(), rot @ data.qvel[r.root_angvel],
                        data.qpos[r.qpos_idx].copy(), data.qvel[r.qvel_idx].copy())


def shifted(est: BodyEstimate, dx: float, dy: float, tick: int) -> BodyEstimate:
    pos = est.position + np.array([dx, dy, 0.0])
    return BodyEstimate(tick, pos, est.quat, est.linear_velocity, est.angular_velocity, est.q, est.dq)


def test_standing_reference_is_the_centre_of_the_feet(home_estimate):
    """A stand after a walk: the position integrated from the command (p_des) lies 0.12 m behind the body,
    behind both feet. Standing, the planner must hold the CoM over the feet instead (it once drove the CoM
    to the edge of the support and the robot fell over)."""
    kin = BipedKinematics()
    planner = LocomotionPlanner(PlannerConfig(gait="stand"), kin)
    planner.update(0.0, home_estimate, np.zeros(3), np.zeros(2))
    est = shifted(home_estimate, 0.03, -0.01, 30)  # the body has drifted 3 cm forward of its feet ...
    planner.p_des = est.position[:2] - np.array([0.12, 0.0])  # ... and p_des is far behind it
    legs = kin.update(est.position, est.quat, est.q)
    centre = np.mean([legs[leg].foot_pos[:2] for leg in LEGS], axis=0)
    planner.update(0.03, est, np.zeros(3), np.zeros(2))
    np.testing.assert_allclose(planner.p_des, centre, atol=1e-9)
    assert planner.last_result.success


def test_walking_reference_integrates_the_command(home_estimate):
    """Walking, p_des follows the integrated velocity command (within its lead clamp), not the feet."""
    planner = LocomotionPlanner(PlannerConfig(gait="walk"), BipedKinematics())
    planner.update(0.0, home_estimate, np.array([0.5, 0.0, 0.0]), np.zeros(2))
    p0 = planner.p_des.copy()
    est = BodyEstimate(30, home_estimate.position, home_estimate.quat, home_estimate.linear_velocity,
                       home_estimate.angular_velocity, home_estimate.q, home_estimate.dq)
    planner.update(0.03, est, np.array([0.5, 0.0, 0.0]), np.zeros(2))
    np.testing.assert_allclose(planner.p_des - p0, [0.5 * 0.03, 0.0], atol=1e-12)


# --- the pure pieces of LocomotionPlanner.update ---------------------------------------------------------


def test_clamped_integral_integrates_then_clamps():
    out = clamped_integral(np.array([0.1, -0.1]), 2.0, np.array([0.5, -0.5]), 0.03, 0.2)
    np.testing.assert_allclose(out, [0.1 + 2.0 * 0.5 * 0.03, -0.1 - 2.0 * 0.5 * 0.03])
    np.testing.assert_array_equal(clamped_integral(np.array([0.19, -0.19]), 2.0, np.array([1.0, -1.0]), 0.03,
                                                   0.2), [0.2, -0.2])


def test_desired_position_starts_at_the_body_and_integrates_the_command_in_the_yaw_frame():
    pos = np.array([1.0, 2.0, 0.5])
    first = desired_position(None, pos, 0.3, np.array([1.0, 0.0, 0.0]), None, None, 0.1)
    np.testing.assert_array_equal(first, pos[:2])
    # facing +y (yaw pi/2), vx 1 m/s for 0.03 s moves p_des 0.03 m along +y
    p = desired_position(pos[:2], pos, np.pi / 2, np.array([1.0, 0.0, 0.0]), 0.03, None, 0.1)
    np.testing.assert_allclose(p, [1.0, 2.03], atol=1e-12)


def test_desired_position_clamps_its_lead_and_stands_over_the_support():
    pos = np.array([0.0, 0.0, 0.5])
    far = desired_position(np.array([0.5, -0.5]), pos, 0.0, np.zeros(3), 0.03, None, 0.1)
    np.testing.assert_allclose(far, [0.1, -0.1])
    centre = np.array([0.02, -0.01])
    np.testing.assert_allclose(desired_position(np.array([0.5, -0.5]), pos, 0.0, np.zeros(3), 0.03, centre,
                                                0.1), centre)


def test_desired_yaw_integrates_the_rate_clamps_and_wraps():
    assert desired_yaw(None, 0.4, 1.0, 0.0, 0.3) == 0.4
    assert desired_yaw(0.4, 0.4, 1.0, 0.03, 0.3) == pytest.approx(0.43)
    assert desired_yaw(1.4, 0.4, 1.0, 0.03, 0.3) == pytest.approx(0.7)  # clamped to 0.3 rad ahead
    # 0.1 rad ahead across the +-pi seam: not clamped, and continuous with the yaw
    assert desired_yaw(np.pi - 0.05, -np.pi + 0.05, 0.0, 0.03, 0.3) == pytest.approx(-np.pi - 0.05)


def test_reference_trajectory_straight_walk():
    x_ref, yaws = reference_trajectory(np.array([1.0, 0.5]), 0.0, np.array([0.5, 0.1, 0.0]),
                                       np.array([0.02, -0.05]), 0.55, 0.03, 10)
    assert x_ref.shape == (10, 13) and yaws.shape == (10,)
    i = np.arange(1, 11)
    np.testing.assert_allclose(x_ref[:, 3], 1.0 + 0.5 * 0.03 * i)
    np.testing.assert_allclose(x_ref[:, 4], 0.5 + 0.1 * 0.03 * i)
    np.testing.assert_allclose(x_ref[:, 9:11], np.tile([0.5, 0.1], (10, 1)))
    np.testing.assert_array_equal(x_ref[:, 0:2], np.tile([0.02, -0.05], (10, 1)))
    np.testing.assert_array_equal(x_ref[:, 5], 0.55)
    np.testing.assert_array_equal(x_ref[:, 12], 9.81)
    np.testing.assert_array_equal(x_ref[:, [6, 7, 8, 11]], 0.0)


def test_reference_trajectory_turning_rotates_the_velocity_with_the_yaw():
    wz, dt = 1.0, 0.03
    x_ref, yaws = reference_trajectory(np.zeros(2), 0.2, np.array([0.5, 0.0, wz]), np.zeros(2), 0.5, dt, 10)
    np.testing.assert_allclose(yaws, 0.2 + wz * dt * np.arange(1, 11))
    np.testing.assert_array_equal(x_ref[:, 2], yaws)
    np.testing.assert_array_equal(x_ref[:, 8], wz)
    np.testing.assert_allclose(x_ref[:, 9], 0.5 * np.cos(yaws))
    np.testing.assert_allclose(x_ref[:, 10], 0.5 * np.sin(yaws))
    np.testing.assert_allclose(x_ref[:, 3:5], np.cumsum(x_ref[:, 9:11] * dt, axis=0))


HIPS = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])  # m, trunk-fixed hip offsets (left, right)
PLACEMENT = FootPlacementConfig(velocity_gain=0.1, max_offset=0.25, lateral_inset=0.03)


def test_touchdown_target_is_eq_29_at_the_hip_predicted_at_touchdown():
    """Left foot in swing, landing in 0.1 s; walking at 0.5 m/s commanded 0.4 m/s along +x, yaw 0."""
    feet = np.array([[0.0, 0.1, 0.0], [0.05, -0.1, 0.0]])
    pos, vel = np.array([0.0, 0.0, 0.5]), np.array([0.5, 0.0, 0.0])
    td, td_yaw = touchdown_targets(1.0, np.array([0.95, np.inf]), np.array([0.15, 0.0]), feet,
                                   np.array([0.0, 0.1]), pos, vel, 0.0, np.array([0.4, 0.0, 0.0]), HIPS,
                                   np.zeros(2), np.array([0.15, 0.15]), 0.02, PLACEMENT)
    lead = 0.1
    hip_x, hip_y = 0.5 * lead, 0.1 - 0.03  # moved by v over the lead; inset toward the centre line
    # eq. (29) p_hip + v T_stance / 2, plus k_v (v - v_cmd)
    np.testing.assert_allclose(td[0], [hip_x + 0.5 * 0.15 / 2 + 0.1 * (0.5 - 0.4), hip_y, 0.02], atol=1e-12)
    np.testing.assert_array_equal(td[1], feet[1])  # no swing: stays where it is
    np.testing.assert_array_equal(td_yaw, [0.0, 0.1])


def test_touchdown_targets_turn_with_the_yaw_at_touchdown_and_take_the_shift():
    feet = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
    cmd = np.array([0.0, 0.0, 1.0])
    td, td_yaw = touchdown_targets(1.0, np.array([np.inf, 0.95]), np.array([0.0, 0.15]), feet, np.zeros(2),
                                   np.zeros(3), np.zeros(3), 0.5, cmd, HIPS, np.array([0.02, 0.0]),
                                   np.array([0.15, 0.15]), 0.0, PLACEMENT)
    yaw_td = 0.5 + 1.0 * 0.1
    assert td_yaw[1] == pytest.approx(yaw_td)
    c, s = np.cos(yaw_td), np.sin(yaw_td)
    rel = np.array([0.02, -0.1 + 0.03])  # hip offset moved inward, plus the placement shift
    np.testing.assert_allclose(td[1, :2], [c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]], atol=1e-12)


def test_capture_placement_moves_only_a_swinging_foot_with_the_other_standing():
    """Right foot swinging (lands in 0.1 s), left standing at y = 0.07; the CoM moves 0.76 m/s to the right
    (a 90 N push for 0.1 s): gain 1 puts the right target on the capture target (biped_gait.capture),
    laterally only; gain 0 is eq. (29) as it was."""
    from biped_gait.capture import capture_target

    feet = np.array([[0.0, 0.07, 0.0], [0.0, -0.07, 0.0]])
    pos, vel = np.array([0.0, 0.0, 0.5]), np.array([0.5, -0.76, 0.0])
    args = (1.0, np.array([np.inf, 0.95]), np.array([0.0, 0.15]), feet, np.zeros(2), pos, vel, 0.0,
            np.array([0.5, 0.0, 0.0]), HIPS, np.zeros(2), np.array([0.15, 0.15]), 0.0)
    plain, _ = touchdown_targets(*args, PLACEMENT)
    capture = dataclasses.replace(PLACEMENT, capture_gain=1.0)
    td, _ = touchdown_targets(*args, capture)
    width = 0.2 - 2 * 0.03
    np.testing.assert_array_equal(td[0], plain[0])  # the standing foot
    assert td[1, 0] == plain[1, 0]
    assert td[1, 1] == pytest.approx(capture_target(0.07, 0.0, -0.76, 0.1, 1.0, width, 0.15, 0.5))
    assert td[1, 1] < plain[1, 1] - 0.05  # further out than eq. (29)
    deadband = dataclasses.replace(PLACEMENT, capture_gain=1.0, capture_deadband=1.0)
    np.testing.assert_array_equal(touchdown_targets(*args, deadband)[0], plain)
    # the next swing of a foot standing now is not moved (no prediction over the other foot's swing)
    later = (1.0, np.array([1.2, np.inf]), np.array([0.15, 0.0])) + args[3:]
    np.testing.assert_array_equal(touchdown_targets(*later, capture)[0],
                                  touchdown_targets(*later, PLACEMENT)[0])


def test_horizon_feet_switch_to_the_target_at_touchdown():
    """Left foot lands at t = 1.05 s; over a horizon from t = 1.0 s in steps of 0.03 s it is at its target
    from step 2 (t = 1.06 s) on. The right foot has no swing and stays."""
    feet = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
    target = np.array([0.2, 0.1, 0.0])
    touchdown = np.array([target, feet[1]])
    pos = np.array([0.01, 0.0, 0.5])
    x_ref = np.zeros((10, 13))
    x_ref[:, 3] = 0.02 * np.arange(1, 11)
    x_ref[:, 5] = 0.5
    r, yaws = horizon_feet(1.0, 0.03, pos, x_ref, feet, np.array([0.0, 0.0]), touchdown, np.array([0.3, 0.0]),
                           np.array([0.9, np.inf]), np.array([0.15, 0.0]))
    assert r.shape == (10, 2, 3) and yaws.shape == (10, 2)
    np.testing.assert_allclose(r[0, 0], feet[0] - pos)  # step 0 from the current CoM
    np.testing.assert_allclose(r[1, 0], feet[0] - [0.02, 0.0, 0.5])  # later steps from the reference
    np.testing.assert_allclose(r[2, 0], target - [0.04, 0.0, 0.5])
    np.testing.assert_array_equal(yaws[:, 0], [0.0, 0.0] + [0.3] * 8)
    np.testing.assert_array_equal(yaws[:, 1], 0.0)
    np.testing.assert_allclose(r[:, 1], feet[1] - np.c_[np.r_[0.01, x_ref[:9, 3]], np.zeros(10),
                                                        np.full(10, 0.5)])


def test_update_exposes_the_problem_it_solved(home_estimate):
    planner = LocomotionPlanner(PlannerConfig(gait="walk"), BipedKinematics())
    plan = planner.update(0.0, home_estimate, np.array([0.3, 0.0, 0.0]), np.zeros(2))
    prob = planner.last_problem
    assert prob.x_ref.shape == (10, 13) and prob.r_feet.shape == (10, 2, 3)
    np.testing.assert_array_equal(prob.contact[0], plan.mpc_contact)
    np.testing.assert_array_equal(planner.mpc.solve(prob).wrenches, plan.wrenches)


def test_contact_fractions_double_support_only():
    """fractional_contact 'double': a step both feet begin in stance keeps its shares, a stance foot of any
    other step is planned for the whole step (1), a swing foot stays 0."""
    from biped_mpc.planner import contact_fractions

    shares = np.array([[0.5, 0.5], [0.0, 0.0], [1.0, 0.0], [0.5, 0.0], [1.0, 1.0]])
    np.testing.assert_array_equal(contact_fractions(shares, False), shares)
    np.testing.assert_array_equal(contact_fractions(shares, True),
                                  [[0.5, 0.5], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
