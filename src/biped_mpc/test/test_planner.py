"""Planner reference: where the CoM is asked to be."""

import numpy as np
import pytest
from biped_mpc.kinematics import LEGS, BipedKinematics
from biped_mpc.planner import LocomotionPlanner, PlannerConfig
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
