"""Low-level controller: the stance map tau = -J^T [F; M] against MuJoCo's inverse dynamics for the static
home pose, torque clamp, finiteness, and the stale-plan watchdog."""

import mujoco
import numpy as np
import pytest
from biped_gait.swing import swing_trajectory
from biped_mpc.kinematics import LEGS, BipedKinematics
from biped_mpc.lowlevel import LowLevelConfig, LowLevelController
from biped_mpc.mpc import ConvexMpc, MpcConfig, MpcProblem
from biped_mpc.state import BodyEstimate, Plan

from biped_sim import robot_model

LIMIT = 33.5


@pytest.fixture(scope="module")
def home():
    model, data, r = robot_model.load()
    return model, data, r, BipedKinematics()


def estimate(r, data, tick=0) -> BodyEstimate:
    rot = data.xmat[r.trunk_id].reshape(3, 3)
    return BodyEstimate(tick, data.qpos[r.root_pos].copy(), data.qpos[r.root_quat].copy(),
                        data.qvel[r.root_linvel].copy(), rot @ data.qvel[r.root_angvel],
                        data.qpos[r.qpos_idx].copy(), data.qvel[r.qvel_idx].copy())


def stance_plan(wrenches, tick=0) -> Plan:
    return Plan(tick=tick, wrenches=np.asarray(wrenches, float), mpc_contact=np.ones(2, bool), valid=True,
                gait="stand", phase=0.0, swing_start=np.full(2, np.inf), swing_duration=np.zeros(2),
                touchdown=np.zeros((2, 3)), touchdown_yaw=np.zeros(2), apex_height=0.1)


def static_inverse_dynamics(model, data, r):
    """At home with qvel = qacc = 0 and no contacts: qfrc_inverse (nv,) = the gravity generalized force, and
    the MuJoCo site Jacobians (2, 6, nv) of the foot points."""
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    saved = model.opt.disableflags
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    try:
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        mujoco.mj_inverse(model, data)
    finally:
        model.opt.disableflags = saved
    jacs = np.zeros((2, 6, model.nv))
    for i, leg in enumerate(LEGS):
        mujoco.mj_jacSite(model, data, jacs[i, :3], jacs[i, 3:], r.site_ids[f"{leg}_foot"])
    return data.qfrc_inverse.copy(), jacs


def test_stance_torques_match_mujoco_inverse_dynamics(home):
    """Static equilibrium of the floating robot: qfrc_inverse = S^T tau + sum_i J_i^T W_i. The ground wrenches
    W that balance the free-joint rows give the exact joint torques tau = qfrc_inverse_joints - J_joints^T W.
    The low level sends -J^T W: it omits only the legs' own gravity torques (qfrc_inverse on the joint rows,
    the legs are 2 kg of 11.84): that is the 0.4 N m tolerance below and all it covers."""
    model, data, r, kin = home
    g_gen, jacs = static_inverse_dynamics(model, data, r)
    base = np.r_[r.root_linvel.start:r.root_angvel.stop]
    a_base = np.hstack([jacs[i][:, base].T for i in range(2)])  # (6, 12)
    w = np.linalg.lstsq(a_base, g_gen[base], rcond=None)[0].reshape(2, 6)
    np.testing.assert_allclose(a_base @ w.reshape(-1), g_gen[base], atol=1e-9)
    assert w[:, 2].sum() == pytest.approx(model.body_mass.sum() * 9.81, rel=1e-9)  # carries the weight
    tau_exact = g_gen[r.qvel_idx] - sum(jacs[i][:, r.qvel_idx].T @ w[i] for i in range(2))
    ll = LowLevelController(LowLevelConfig(), kin)
    tau = ll.step(estimate(r, data), stance_plan(w))
    assert ll.mode == ll.MODE_NORMAL
    # the J^T map itself agrees with MuJoCo's to 1e-9
    np.testing.assert_allclose(tau, tau_exact - g_gen[r.qvel_idx], atol=1e-9)
    # against the full inverse dynamics: within the legs' gravity torques (measured 0.36 N m at the hip pitch)
    leg_gravity = np.abs(g_gen[r.qvel_idx])
    assert leg_gravity.max() < 0.4
    np.testing.assert_allclose(tau, tau_exact, atol=0.4)
    assert np.abs(tau_exact).max() > 3.0  # the comparison is not between two near-zero vectors


def test_mpc_standing_wrench_through_lowlevel(home):
    """The MPC's standing wrench at home nearly balances the full robot (its single rigid body has the whole
    mass at the trunk CoM), and its torques match the inverse-dynamics torques for that wrench."""
    model, data, r, kin = home
    g_gen, jacs = static_inverse_dynamics(model, data, r)
    est = estimate(r, data)
    legs = kin.update(est.position, est.quat, est.q)
    cfg = MpcConfig()
    k = cfg.horizon
    feet = np.array([legs[leg].foot_pos for leg in LEGS])
    x0 = np.r_[0, 0, 0, est.position, np.zeros(6), 9.81]
    prob = MpcProblem(x0, np.tile(x0, (k, 1)), np.ones((k, 2), bool), np.tile(feet - est.position, (k, 1, 1)),
                      np.zeros((k, 2)), np.array([legs[leg].jacobian for leg in LEGS]), 0.0)
    res = ConvexMpc(cfg).solve(prob)
    assert res.success
    w = res.wrenches
    base = np.r_[r.root_linvel.start:r.root_angvel.stop]
    residual = g_gen[base] - sum(jacs[i][:, base].T @ w[i] for i in range(2))
    assert np.abs(residual[:3]).max() < 0.02 * 116.15  # net force within 2% of the weight
    # about the trunk origin: the legs' weight acts off the trunk CoM (bent knees), which the single-body
    # model does not see; measured 0.72 N m in pitch, nothing in roll and yaw
    assert np.abs(residual[[3, 5]]).max() < 1e-6
    assert abs(residual[4]) < 1.0
    tau = LowLevelController(LowLevelConfig(), kin).step(est, stance_plan(w))
    tau_id = g_gen[r.qvel_idx] - sum(jacs[i][:, r.qvel_idx].T @ w[i] for i in range(2))
    np.testing.assert_allclose(tau, tau_id, atol=0.4)
    np.testing.assert_allclose(tau[:5], tau[5:] * np.array([-1, -1, 1, 1, 1]), atol=0.05)  # mirror symmetric


def test_torques_clamped_and_finite(home):
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    mujoco.mj_forward(model, data)
    ll = LowLevelController(LowLevelConfig(), kin)
    w = np.zeros((2, 6))
    w[:, 0] = 5e3  # huge forward push
    w[:, 2] = 1e4
    tau = ll.step(estimate(r, data), stance_plan(w))
    assert np.all(np.isfinite(tau))
    assert np.abs(tau).max() == LIMIT
    assert np.all(np.abs(tau) <= LIMIT)
    rng = np.random.default_rng(0)
    for _ in range(50):
        tau = ll.step(estimate(r, data), stance_plan(rng.normal(scale=300, size=(2, 6))))
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= LIMIT)


@pytest.mark.parametrize("bad", ["q", "dq", "quat", "wrench", "velocity"])
def test_non_finite_input_gives_finite_safe_torques(home, bad):
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    ll = LowLevelController(LowLevelConfig(), kin)
    est = estimate(r, data)
    est.dq = np.linspace(-2, 2, 10)
    w = np.zeros((2, 6))
    w[:, 2] = 58.0
    if bad == "q":
        est.q[3] = np.nan
    elif bad == "dq":
        est.dq[2] = np.inf
    elif bad == "quat":
        est.quat[:] = np.nan
    elif bad == "wrench":
        w[1, 4] = np.nan
    else:
        est.linear_velocity[0] = -np.inf
    tau = ll.step(est, stance_plan(w))
    assert np.all(np.isfinite(tau))
    assert ll.mode == ll.MODE_SAFE
    expected = -1.0 * np.nan_to_num(est.dq, nan=0.0, posinf=0.0, neginf=0.0)  # joint damping 1 N m s/rad
    np.testing.assert_allclose(tau, expected)


def test_stale_plan_safe_mode_and_recovery(home):
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    ll = LowLevelController(LowLevelConfig(), kin)
    w = np.zeros((2, 6))
    w[:, 2] = 58.0
    plan = stance_plan(w, tick=300)
    est = estimate(r, data)
    est.dq = np.full(10, 0.5)
    assert np.all(ll.step(est, None) == -0.5) and ll.mode == ll.MODE_SAFE  # no plan yet
    normal = None
    for tick in (300, 330, 389, 390):
        est.tick = tick
        tau = ll.step(est, plan)
        assert ll.mode == ll.MODE_NORMAL, tick
        normal = tau if normal is None else normal
        np.testing.assert_allclose(tau, normal)
    for tick in (391, 500):  # older than 90 ticks (3 MPC periods)
        est.tick = tick
        tau = ll.step(est, plan)
        assert ll.mode == ll.MODE_SAFE, tick
        np.testing.assert_allclose(tau, -0.5)
    fresh = stance_plan(w, tick=480)
    tau = ll.step(est, fresh)  # data returns: back to normal
    assert ll.mode == ll.MODE_NORMAL
    np.testing.assert_allclose(tau, normal)


def test_swing_leg_pd(home):
    """A swing leg at rest at its liftoff point gets (almost) nothing; mid-swing, tau = J_v^T F with F =
    Kp (p_d - p) + Kd (v_d - v), its x, y part capped at swing_force_limit (the PD alone: feedforward off;
    the foot trails its curve by less than the reflex's threshold, so no lift)."""
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    mujoco.mj_forward(model, data)
    cfg = LowLevelConfig(swing_feedforward=0.0)
    ll = LowLevelController(cfg, kin)
    est = estimate(r, data, tick=600)
    legs = kin.update(est.position, est.quat, est.q)
    foot = legs["right"].foot_pos
    w = np.zeros((2, 6))
    w[0, 2] = 116.0
    plan = stance_plan(w, tick=600)
    plan.mpc_contact = np.array([True, False])
    plan.swing_start = np.array([np.inf, 0.6])
    plan.swing_duration = np.array([0.0, 0.15])
    plan.touchdown = np.array([legs["left"].foot_pos, foot + np.array([0.1, 0.0, 0.0])])
    tau = ll.step(est, plan)
    np.testing.assert_allclose(tau[5:], 0.0, atol=1e-6)  # phase 0: p_d = p, v_d = 0, foot flat
    np.testing.assert_allclose(ll.liftoff[1], foot)
    apex = cfg.swing.apex_phase * (1 - cfg.swing.land_early)  # 0.4 (1 - 0.05) = 0.38: the apex, tick 657
    est.tick = 600 + round(apex * 150)
    assert est.tick * 1e-3 == pytest.approx(0.6 + apex * 0.15, abs=1e-12)
    tau = ll.step(est, plan)
    p_d, v_d = swing_trajectory(foot, plan.touchdown[1], apex, 0.15, cfg.swing)
    assert p_d[2] == pytest.approx(foot[2] + cfg.swing.apex_height, abs=1e-12)
    force = np.array(cfg.kp_swing) * (p_d - foot) + np.array(cfg.kd_swing) * v_d
    assert np.hypot(*force[:2]) > cfg.swing_force_limit > 0  # the cap bites here
    force[:2] *= cfg.swing_force_limit / np.hypot(*force[:2])
    expected = legs["right"].jacobian[:3].T @ force
    np.testing.assert_allclose(tau[5:], np.clip(expected, -LIMIT, LIMIT), atol=1e-6)
    np.testing.assert_allclose(ll.desired_foot[1], p_d, atol=1e-12)


def _fixed_trunk_swing(home, feedforward: float) -> tuple[float, float]:
    """Max and final swing-foot tracking error (m) of a fast swing (0.15 m forward, 0.05 m up, 0.15 s) with
    the trunk held still 1 m up (no contact) in MuJoCo, for a feedforward gain."""
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    data.qpos[r.root_pos] = [0.0, 0.0, 1.0]
    mujoco.mj_forward(model, data)
    trunk_qpos = data.qpos[:7].copy()
    ll = LowLevelController(LowLevelConfig(swing_feedforward=feedforward), kin)
    legs = kin.update(data.qpos[r.root_pos].copy(), data.qpos[r.root_quat].copy(),
                      data.qpos[r.qpos_idx].copy())
    plan = stance_plan(np.zeros((2, 6)))
    plan.gait = "walk"
    plan.mpc_contact = np.array([True, False])
    plan.swing_start = np.array([np.inf, 0.0])
    plan.swing_duration = np.array([0.0, 0.15])
    plan.touchdown = np.array([legs["left"].foot_pos, legs["right"].foot_pos + np.array([0.15, 0.0, 0.05])])
    errors = []
    for tick in range(150):
        tau = ll.step(estimate(r, data, tick), plan)
        foot = data.site_xpos[r.site_ids["right_foot"]]
        errors.append(np.linalg.norm(ll.desired_foot[1] - foot))
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
        data.qpos[:7] = trunk_qpos  # the trunk held still
        data.qvel[:6] = 0.0
    return max(errors[1:]), errors[-1]


def test_swing_feedforward_removes_the_pd_lag(home):
    """The inverse-dynamics feedforward (M_ll ddq_d + h_l) halves the lag of the PD alone on a fast swing:
    measured max error 60 -> 30 mm, at the end 39 -> 21 mm (what remains: the curve's initial acceleration
    step needs more than the 33.5 N m clamp, and the speed governor brakes above 15 rad/s)."""
    pd_max, pd_end = _fixed_trunk_swing(home, 0.0)
    ff_max, ff_end = _fixed_trunk_swing(home, 1.0)
    assert pd_max > 0.04
    assert ff_max < 0.6 * pd_max
    assert ff_end < 0.7 * pd_end


def test_stance_speed_brake_acts_only_above_the_soft_limit(home):
    """A stance joint faster than soft_speed_limit (a foot pivoting on a stair edge) is braked by
    stance_speed_brake times the excess, on top of -J^T W; slower joints keep exactly -J^T W."""
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    mujoco.mj_forward(model, data)
    w = np.zeros((2, 6))
    w[:, 2] = 58.0
    est = estimate(r, data)
    dq = np.zeros(10)
    dq[4], dq[8], dq[9] = 25.0, -14.0, -18.0  # left ankle 10 rad/s over, right knee under, right ankle 3 over
    est = BodyEstimate(est.tick, est.position, est.quat, est.linear_velocity, est.angular_velocity, est.q, dq)
    plain = LowLevelController(LowLevelConfig(stance_speed_brake=0.0), kin).step(est, stance_plan(w))
    braked = LowLevelController(LowLevelConfig(stance_speed_brake=5.0), kin).step(est, stance_plan(w))
    expected = np.zeros(10)
    expected[4], expected[9] = -5.0 * 10.0, 5.0 * 3.0
    np.testing.assert_allclose(braked, np.clip(plain + expected, -LIMIT, LIMIT), atol=1e-9)
    assert braked[4] < plain[4] and braked[9] > plain[9]


def test_flight_soft_speed_limit_applies_only_while_both_legs_swing(home):
    """A hip at 17 rad/s is braked above soft_speed_limit (15 rad/s) while the other foot stands, and above
    flight_soft_speed_limit (18: not at all) while both legs swing (a hop's flight)."""
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    mujoco.mj_forward(model, data)
    est = estimate(r, data, tick=610)
    dq = np.zeros(10)
    dq[7] = 17.0  # right hip pitch
    est = BodyEstimate(est.tick, est.position, est.quat, est.linear_velocity, est.angular_velocity, est.q, dq)
    legs = kin.update(est.position, est.quat, est.q)

    def right_leg_torque(flight: bool, cfg: LowLevelConfig) -> np.ndarray:
        plan = stance_plan(np.zeros((2, 6)), tick=600)
        plan.gait = "hop"
        plan.mpc_contact = np.array([not flight, False])
        plan.swing_start = np.array([0.6 if flight else np.inf, 0.6])
        plan.swing_duration = np.array([0.075 if flight else 0.0, 0.075])
        plan.touchdown = np.array([legs["left"].foot_pos, legs["right"].foot_pos])
        ll = LowLevelController(cfg, kin)
        ll.step(BodyEstimate(600, est.position, est.quat, est.linear_velocity, est.angular_velocity, est.q,
                             np.zeros(10)), plan)  # lift-off at tick 600: the curves start where the feet are
        return ll.step(est, plan)[5:]

    for flight in (False, True):
        quiet = dict(kd_swing=(0.0, 0.0, 0.0), swing_feedforward=0.0)  # no PD damping, no feedforward
        free = right_leg_torque(flight, LowLevelConfig(speed_brake=0.0, **quiet))
        braked = right_leg_torque(flight, LowLevelConfig(flight_soft_speed_limit=18.0, **quiet))
        assert np.all(np.abs(free) < LIMIT - 10.0)
        expected = 0.0 if flight else -5.0 * 2.0  # speed_brake 5 N m s/rad times the excess over 15
        assert braked[2] - free[2] == pytest.approx(expected, abs=1e-9), flight


def test_limit_horizontal_scales_x_y_only():
    from biped_mpc.lowlevel import limit_horizontal

    f = np.array([30.0, 40.0, -7.0])
    np.testing.assert_array_equal(limit_horizontal(f, 60.0), f)  # under the limit: as it is
    out = limit_horizontal(f, 10.0)
    np.testing.assert_allclose(out, [6.0, 8.0, -7.0])
    np.testing.assert_array_equal(f, [30.0, 40.0, -7.0])  # the input is not changed



def test_late_foot_reaches_down_until_its_contact_switch_closes(home):
    """lowlevel_node.late_extend_speed: the left foot's swing ends at tick 1; while its contact switch is
    open it is not given the stance wrench but keeps reaching down (its PD target sinks at the set speed),
    and once the switch closes (or without a switch, or with the speed 0) it gets -J^T W as before."""
    model, data, r, kin = home
    mujoco.mj_resetDataKeyframe(model, data, r.home_key_id)
    mujoco.mj_forward(model, data)
    w = np.zeros((2, 6))
    w[:, 2] = 58.0
    swing = stance_plan(w)
    swing.mpc_contact = np.array([False, True])
    swing.swing_start = np.array([-0.149, np.inf])
    swing.swing_duration = np.array([0.15, 0.0])
    swing.touchdown = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
    stance = stance_plan(w, tick=1)
    stance.swing_start = np.array([0.151, np.inf])
    stance.swing_duration = np.array([0.15, 0.0])

    def torques(speed: float, touch, ticks: int = 3, sideways: float = 0.0, **cfg) -> list[np.ndarray]:
        ll = LowLevelController(LowLevelConfig(late_extend_speed=speed, **cfg), kin)
        switch = None if touch is None else np.asarray(touch)

        def sensed(k: int):
            est = estimate(r, data, k)
            est.foot_switch = switch  # the estimator passes the switches on
            est.linear_velocity = np.array([0.0, sideways, 0.0])  # m/s, across the feet's heading (yaw 0)
            return est

        out = [ll.step(sensed(0), swing)]
        out += [ll.step(sensed(k), stance) for k in range(1, ticks)]
        return out

    plain = torques(0.0, [False, True])
    for reached in (torques(0.0, None), torques(0.5, None), torques(0.5, [True, True])):
        np.testing.assert_array_equal(reached[1], plain[1])
    # not begun for a foot far from its touch-down point (a swing that lags, not a lower stair), nor while
    # the trunk moves sideways faster than the limit (after a push); begun just under the limit
    far = torques(0.5, [False, True], late_extend_max_offset=1e-6)
    pushed = torques(0.5, [False, True], sideways=0.31, late_extend_max_lateral_speed=0.3)
    for not_reached in (far, pushed):
        np.testing.assert_array_equal(not_reached[1], torques(0.0, [False, True], sideways=0.31)[1]
                                      if not_reached is pushed else plain[1])
    slower = torques(0.5, [False, True], sideways=0.29, late_extend_max_lateral_speed=0.3)
    assert not np.array_equal(slower[1], torques(0.0, [False, True], sideways=0.29)[1])
    late = torques(0.5, [False, True])
    np.testing.assert_array_equal(late[1][5:], plain[1][5:])  # the touching right leg: its wrench
    assert np.abs(late[1][:5] - plain[1][:5]).max() > 1.0  # the left leg reaches instead
    assert not np.array_equal(late[2][:5], late[1][:5])  # its target sinks tick by tick


def test_limit_when_held_back_caps_only_a_force_pulling_along_the_heading():
    from biped_mpc.lowlevel import limit_horizontal, limit_when_held_back

    heading = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    lateral = np.array([-np.sin(0.3), np.cos(0.3), 0.0])
    sideways = 30.0 * heading + 200.0 * lateral + np.array([0.0, 0.0, -7.0])
    np.testing.assert_array_equal(limit_when_held_back(sideways, 60.0, heading), sideways)
    held = 100.0 * heading + 20.0 * lateral
    np.testing.assert_array_equal(limit_when_held_back(held, 60.0, heading), limit_horizontal(held, 60.0))
    np.testing.assert_array_equal(limit_when_held_back(-held, 60.0, heading), limit_horizontal(-held, 60.0))
