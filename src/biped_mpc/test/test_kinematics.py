"""Pinocchio leg kinematics against MuJoCo (same MJCF) and finite differences."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from biped_mpc.kinematics import LEGS, BipedKinematics

from biped_sim import robot_model


@pytest.fixture(scope="module")
def setup():
    model, data, r = robot_model.load()
    return model, data, r, BipedKinematics()


def random_state(model, r, rng):
    qpos = model.key_qpos[r.home_key_id].copy()
    qpos[r.root_pos] = rng.uniform(-1, 1, 3) + np.array([0, 0, 0.5])
    quat = rng.normal(size=4)
    qpos[r.root_quat] = quat / np.linalg.norm(quat)
    lo, hi = model.jnt_range[r.joint_ids].T
    qpos[r.qpos_idx] = rng.uniform(lo, hi)
    qvel = rng.normal(size=model.nv)
    return qpos, qvel


def test_joint_order_matches_mujoco(setup):
    model, _, r, kin = setup
    assert tuple(kin.joint_names) == r.joint_names
    for i, leg in enumerate(LEGS):
        np.testing.assert_array_equal(kin.leg_columns(leg), np.arange(5) + 5 * i)
    assert kin.mass == pytest.approx(float(model.body_mass.sum()), abs=1e-12)


@pytest.mark.parametrize("seed", range(8))
def test_positions_jacobians_velocities_match_mujoco(setup, seed):
    model, data, r, kin = setup
    rng = np.random.default_rng(seed)
    qpos, qvel = random_state(model, r, rng)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    rot = data.xmat[r.trunk_id].reshape(3, 3)
    lin_world = qvel[r.root_linvel]
    ang_world = rot @ qvel[r.root_angvel]  # MuJoCo's free-joint angular velocity is in the body frame
    legs = kin.update(qpos[r.root_pos], qpos[r.root_quat], qpos[r.qpos_idx], lin_world, ang_world,
                      qvel[r.qvel_idx])
    for i, leg in enumerate(LEGS):
        ls = legs[leg]
        sid = r.site_ids[f"{leg}_foot"]
        np.testing.assert_allclose(ls.foot_pos, data.site_xpos[sid], atol=1e-9)
        np.testing.assert_allclose(ls.foot_rot, data.site_xmat[sid].reshape(3, 3), atol=1e-9)
        for site, got in (("toe", ls.toe_pos), ("heel", ls.heel_pos)):
            sid2 = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_{site}")
            np.testing.assert_allclose(got, data.site_xpos[sid2], atol=1e-9)
        hip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_hip_yaw")
        np.testing.assert_allclose(ls.hip_pos, data.xanchor[hip], atol=1e-9)
        jacp = np.zeros((3, model.nv))
        jacr = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        cols = r.qvel_idx[5 * i:5 * i + 5]
        np.testing.assert_allclose(ls.jacobian[:3], jacp[:, cols], atol=1e-9)
        np.testing.assert_allclose(ls.jacobian[3:], jacr[:, cols], atol=1e-9)
        np.testing.assert_allclose(ls.foot_vel, jacp @ qvel, atol=1e-9)
        np.testing.assert_allclose(ls.foot_omega, jacr @ qvel, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_jacobian_matches_finite_differences(setup, seed):
    model, _, r, kin = setup
    rng = np.random.default_rng(100 + seed)
    qpos, _ = random_state(model, r, rng)
    pos, quat, q = qpos[r.root_pos], qpos[r.root_quat], qpos[r.qpos_idx]
    legs = kin.update(pos, quat, q)
    jac = {leg: legs[leg].jacobian.copy() for leg in LEGS}
    h = 1e-6
    for i, leg in enumerate(LEGS):
        fd = np.zeros((6, 5))
        for j in range(5):
            dq = np.zeros(10)
            dq[5 * i + j] = h
            plus = kin.update(pos, quat, q + dq)[leg]
            p_plus, r_plus = plus.foot_pos.copy(), plus.foot_rot.copy()
            minus = kin.update(pos, quat, q - dq)[leg]
            fd[:3, j] = (p_plus - minus.foot_pos) / (2 * h)
            fd[3:, j] = pin.log3(r_plus @ minus.foot_rot.T) / (2 * h)  # world-frame rotation rate
        np.testing.assert_allclose(jac[leg], fd, atol=1e-7)
        # the other leg's joints do not move this foot
        dq = np.zeros(10)
        dq[5 * (1 - i):5 * (1 - i) + 5] = 0.1
        other = kin.update(pos, quat, q + dq)[leg].foot_pos
        np.testing.assert_allclose(other, legs[leg].foot_pos, atol=1e-12)


def test_home_pose_feet_under_hips(setup):
    model, data, r, kin = setup
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    legs = kin.update(data.qpos[r.root_pos], data.qpos[r.root_quat], data.qpos[r.qpos_idx])
    for leg in LEGS:
        ls = legs[leg]
        np.testing.assert_allclose(ls.foot_pos[:2], ls.hip_pos[:2], atol=1e-6)
        np.testing.assert_allclose(ls.foot_rot, np.eye(3), atol=1e-6)  # foot flat at home
    assert legs["left"].foot_pos[1] == pytest.approx(-legs["right"].foot_pos[1], abs=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_leg_dynamics_match_mujoco(setup, seed):
    """M_ll (with the joints' armature) and h_l against MuJoCo's mass matrix and bias forces; dJ/dt dq of the
    foot point against a finite difference of J(q) dq along dq (the joints only moving, no acceleration).
    The trunk's linear velocity is zero here: MuJoCo's free-joint acceleration is the world acceleration of
    the origin, Pinocchio's the spatial one (they differ by omega x v), so "trunk not accelerating" differs
    between the two by that term."""
    model, data, r, kin = setup
    rng = np.random.default_rng(10 + seed)
    qpos, qvel = random_state(model, r, rng)
    qvel[r.root_linvel] = 0.0
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    rot = data.xmat[r.trunk_id].reshape(3, 3)
    args = (qpos[r.root_pos], qpos[r.root_quat], qpos[r.qpos_idx], qvel[r.root_linvel],
            rot @ qvel[r.root_angvel], qvel[r.qvel_idx])
    kin.update(*args)
    for i, leg in enumerate(LEGS):
        cols = r.qvel_idx[5 * i:5 * i + 5]
        m_ll, h_l, bias = kin.leg_dynamics(leg)
        np.testing.assert_allclose(m_ll, full[np.ix_(cols, cols)], atol=1e-9)
        np.testing.assert_allclose(h_l, data.qfrc_bias[cols], atol=1e-8)
    # finite difference with the trunk at rest and only the joints moving
    dq = rng.normal(size=10)
    eps = 1e-6
    q0 = qpos[r.qpos_idx]
    base = (qpos[r.root_pos], qpos[r.root_quat])
    for leg in LEGS:
        kin.update(*base, q0, np.zeros(3), np.zeros(3), dq)
        _m, _h, bias = kin.leg_dynamics(leg)
        v0 = kin.update(*base, q0 - eps * dq, np.zeros(3), np.zeros(3), dq)[leg]
        v1 = kin.update(*base, q0 + eps * dq, np.zeros(3), np.zeros(3), dq)[leg]
        np.testing.assert_allclose(bias[:3], (v1.foot_vel - v0.foot_vel) / (2 * eps), atol=1e-5)
        np.testing.assert_allclose(bias[3:], (v1.foot_omega - v0.foot_omega) / (2 * eps), atol=1e-5)



@pytest.mark.parametrize("seed", [0, 1, 2])
def test_swing_bias_and_leg_inverse_dynamics_are_leg_dynamics(seed):
    """The low level's feedforward path (swing_bias, then one RNEA) gives leg_dynamics' dJ/dt dq and
    M_ll ddq + h_l, each computed on its own object (Pinocchio's data holds earlier passes' results)."""
    rng = np.random.default_rng(seed)
    fast, ref = BipedKinematics(), BipedKinematics()
    quat = rng.normal(size=4)
    state = (rng.normal(size=3), quat / np.linalg.norm(quat), rng.normal(size=10) * 0.3, rng.normal(size=3),
             rng.normal(size=3), rng.normal(size=10) * 3)
    for kin in (fast, ref):
        kin.update(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(10))  # another state first
        kin.update(*state)
    alone = BipedKinematics()  # each leg's swing_bias with no RNEA in between
    alone.update(*state)
    first = {leg: alone.swing_bias(leg).copy() for leg in LEGS}
    for leg in LEGS:  # the second leg's bias is asked for after the first leg's RNEA
        ddq = rng.normal(size=5) * 50
        bias, tau = fast.swing_bias(leg).copy(), fast.leg_inverse_dynamics(leg, ddq)
        np.testing.assert_array_equal(bias, first[leg])
        m_ll, h_l, ref_bias = ref.leg_dynamics(leg)
        np.testing.assert_allclose(bias, ref_bias, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tau, m_ll @ ddq + h_l, rtol=0, atol=1e-10)


def test_update_reuses_the_relative_pass_and_matches_a_fresh_one():
    """A second update with the same orientation, joints and rates (the low level after the estimator)
    reuses the Pinocchio pass and gives what a fresh object computes; the shared arrays are read-only, and
    a changed joint angle is recomputed."""
    rng = np.random.default_rng(4)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    q, w, dq = rng.normal(size=10) * 0.3, rng.normal(size=3), rng.normal(size=10)
    pos, vel = rng.normal(size=3), rng.normal(size=3)
    cached = BipedKinematics()
    rel, vrel = cached.relative_feet(quat, q, w, dq)  # the estimator's call: trunk at the origin, at rest
    at_origin = BipedKinematics().update(np.zeros(3), quat, q, np.zeros(3), w, dq)
    for i, leg in enumerate(LEGS):
        np.testing.assert_array_equal(rel[i], at_origin[leg].foot_pos)
        np.testing.assert_array_equal(vrel[i], at_origin[leg].foot_vel)
    hit = cached.update(pos, quat, q, vel, w, dq)
    fresh = BipedKinematics().update(pos, quat, q, vel, w, dq)
    for leg in LEGS:
        for field in ("foot_pos", "foot_vel", "foot_rot", "foot_omega", "jacobian", "hip_pos", "toe_pos",
                      "heel_pos"):
            np.testing.assert_array_equal(getattr(hit[leg], field), getattr(fresh[leg], field))
        with pytest.raises(ValueError):
            hit[leg].jacobian[0, 0] = 1.0
    q2 = q.copy()
    q2[3] += 0.1
    moved = cached.update(pos, quat, q2, vel, w, dq)
    np.testing.assert_array_equal(moved["left"].foot_pos, BipedKinematics().update(pos, quat, q2, vel, w,
                                                                                   dq)["left"].foot_pos)
    assert not np.array_equal(moved["left"].foot_pos, hit["left"].foot_pos)
