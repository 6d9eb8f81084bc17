"""The legs' angular momentum model (biped_mpc.leg_momentum, BipedKinematics.centroidal_legs) against
MuJoCo, with the robot in free flight."""

import mujoco
import numpy as np
import pytest
from biped_mpc.kinematics import LEGS, BipedKinematics
from biped_mpc.leg_momentum import flight_inertia, leg_angular_momentum, omega_increments

from biped_sim import robot_model


@pytest.fixture(scope="module")
def flight():
    """The robot 1 m up without gravity, legs driven by hip-pitch and knee torques for 60 ms (no contact)."""
    model, data, r = robot_model.load()
    model.opt.gravity[:] = 0.0
    data.qpos[r.root_pos.start + 2] += 1.0
    mujoco.mj_forward(model, data)
    samples = []
    for _ in range(60):
        tau = np.zeros(model.nu)
        tau[[2, 7]] = (8.0, -6.0)  # left hip pitch forward, right backward: pitch and yaw reactions
        tau[[3, 8]] = (-5.0, 5.0)
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
        rot = data.xmat[r.trunk_id].reshape(3, 3)
        samples.append((data.qpos[r.root_pos].copy(), data.qpos[r.root_quat].copy(),
                        data.qpos[r.qpos_idx].copy(), data.qvel[r.qvel_idx].copy(),
                        rot @ data.qvel[r.root_angvel]))
    return samples


def test_composite_momentum_is_conserved_in_flight(flight):
    """h = I_c omega + h_legs is constant in free flight although the trunk turns at several rad/s (to 3 %:
    the rotors' armature, 0.005 kg m^2 per joint in the MJCF, carries momentum Pinocchio's model does not)."""
    kin = BipedKinematics()
    h = []
    for pos, quat, q, dq, omega in flight:
        kin.update(pos, quat, q)
        ag, inertia_c = kin.centroidal_legs()
        h.append(inertia_c @ omega + ag @ dq)
    h = np.array(h)
    omegas = np.array([s[4] for s in flight])
    assert np.abs(omegas).max() > 1.0  # the legs really turned the trunk
    assert np.abs(h - h[0]).max() < 0.03 * np.abs(inertia_c @ omegas.T).max()


def test_predicted_trunk_rotation_from_foot_velocities(flight):
    """omega_increments from the feet's twists relative to the trunk (through J^+ and A_G at each end of the
    flight) predicts the trunk's angular-velocity change over the flight within 10 %."""
    kin = BipedKinematics()
    cols = [kin.leg_columns(leg) for leg in LEGS]
    h = []
    for pos, quat, q, dq, _ in (flight[0], flight[-1]):
        legs = kin.update(pos, quat, q)
        jacs = np.array([legs[leg].jacobian for leg in LEGS])
        twist = np.array([legs[leg].jacobian @ dq[kin.leg_columns(leg)] for leg in LEGS])[None]  # (1, 2, 6)
        ag, inertia_c = kin.centroidal_legs()
        h.append(leg_angular_momentum(ag, jacs, cols, twist)[0])
    d_omega = omega_increments(np.array(h), inertia_c)[0]
    actual = flight[-1][4] - flight[0][4]
    assert np.linalg.norm(actual) > 1.0
    assert np.linalg.norm(d_omega - actual) < 0.1 * np.linalg.norm(actual)


def test_momentum_of_planned_foot_velocities_is_linear_and_zero_at_rest():
    rng = np.random.default_rng(0)
    jacs = rng.normal(size=(2, 6, 5))
    ag = rng.normal(size=(3, 10))
    cols = [np.arange(5), np.arange(5, 10)]
    v = rng.normal(size=(4, 2, 3))
    h = leg_angular_momentum(ag, jacs, cols, v)
    np.testing.assert_allclose(leg_angular_momentum(ag, jacs, cols, 2 * v), 2 * h)
    np.testing.assert_allclose(leg_angular_momentum(ag, jacs, cols, np.zeros((1, 2, 3))), 0.0)
    assert omega_increments(np.vstack([h, h[-1:]]), np.eye(3))[-1] == pytest.approx(np.zeros(3))


def test_flight_inertia_is_the_composite_inertia_with_the_feet_on_world_paths():
    """h = I_c omega + sum G (v_foot - v_c - omega x r) equals I_f omega + sum G (v_foot - v_c) with
    I_f = flight_inertia(...), for any omega: the trunk's turning moved into the inertia."""
    rng = np.random.default_rng(1)
    jacs = rng.normal(size=(2, 6, 5))
    ag = rng.normal(size=(3, 10))
    cols = [np.arange(5), np.arange(5, 10)]
    r = rng.normal(size=(2, 3))
    inertia_c = np.diag([0.19, 0.2, 0.04])
    omega, v = rng.normal(size=3), rng.normal(size=(1, 2, 3))
    rel = v - np.cross(omega, r)[None]
    lhs = inertia_c @ omega + leg_angular_momentum(ag, jacs, cols, rel)[0]
    rhs = flight_inertia(ag, jacs, cols, r, inertia_c) @ omega + leg_angular_momentum(ag, jacs, cols, v)[0]
    np.testing.assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-12)


def test_flight_inertia_in_pitch_is_far_below_the_composite_at_home():
    """At the home pose the trunk's pitch inertia with the feet on their paths is ~0.07 kg m^2 against the
    composite 0.19: a leg swung in flight turns the trunk ~2.7x more than I_c predicts."""
    kin = BipedKinematics()
    model, data, r = robot_model.load()
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    legs = kin.update(data.qpos[r.root_pos].copy(), data.qpos[r.root_quat].copy(),
                      data.qpos[r.qpos_idx].copy())
    ag, inertia_c = kin.centroidal_legs()
    jacs = np.array([legs[leg].jacobian for leg in LEGS])
    r_feet = np.array([legs[leg].foot_pos for leg in LEGS]) - data.qpos[r.root_pos]
    inertia_f = flight_inertia(ag, jacs, [kin.leg_columns(leg) for leg in LEGS], r_feet, inertia_c)
    assert inertia_c[1, 1] == pytest.approx(0.195, abs=0.01)
    assert 0.05 < inertia_f[1, 1] < 0.09


def test_attitude_increments_integrate_the_momentum_within_each_step():
    """-R_z^T I^-1 int (h - h_i): a ramp of h over a step gives half its change times dt; a ramp over the
    second half only (a hop's lift-off in the middle of the step) a quarter, exactly with 4 substeps
    (Simpson is exact on each linear piece); yawed, the pitch axis turns with R_z^T."""
    from biped_mpc.dynamics import rot_z
    from biped_mpc.leg_momentum import attitude_increments

    dt, inv = 0.03, np.diag([1 / 0.2, 1 / 0.07, 1 / 0.03])
    tau = np.linspace(0, 1, 9)  # two steps, 4 substeps each
    h = np.zeros((9, 3))
    h[:5, 1] = tau[:5] * 2 * 0.5  # step 0: ramp 0 -> 0.5 N m s
    h[5:, 1] = 0.5 + np.array([0.0, 0.0, 0.5, 1.0]) * 0.4  # step 1: flat, then +0.4 over its second half
    out = attitude_increments(h, np.stack([inv, inv]), 4, dt, np.eye(3))
    np.testing.assert_allclose(out[:, 1], [-0.5 * dt / 2 / 0.07, -0.4 * dt / 4 / 0.07], rtol=1e-12)
    np.testing.assert_allclose(out[:, [0, 2]], 0.0, atol=1e-15)
    yawed = attitude_increments(h, np.stack([inv, inv]), 4, dt, rot_z(np.pi / 2))
    np.testing.assert_allclose(yawed[:, 0], out[:, 1], rtol=1e-12)  # world pitch = body roll at 90 deg
    with pytest.raises(ValueError, match="even"):
        attitude_increments(h, np.stack([inv, inv]), 3, dt, np.eye(3))
