"""The condensed MPC QP (Li & Nguyen eq. (20)-(25)) against a reference interior-point solve, a step-by-step
rollout and a finite-horizon Riccati (LQR) solution."""

import mujoco
import numpy as np
import pytest
import qpsolvers
from biped_mpc.dynamics import N_STATE, continuous_a, continuous_b, discretize, rot_z, wrench_map
from biped_mpc.kinematics import LEGS, BipedKinematics
from biped_mpc.mpc import INF, ConvexMpc, MpcConfig, MpcProblem

from biped_sim import robot_model


@pytest.fixture(scope="module")
def home_legs():
    model, data, r = robot_model.load()
    kin = BipedKinematics()
    pos = data.qpos[r.root_pos].copy()
    quat = data.qpos[r.root_quat].copy()
    legs = kin.update(pos, quat, data.qpos[r.qpos_idx].copy())
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0
    return pos, legs


def make_problem(home_legs, cfg: MpcConfig, contact: np.ndarray, x0_offset=None, yaw: float = 0.0,
                 foot_yaw: float = 0.0, vx: float = 0.0) -> MpcProblem:
    pos, legs = home_legs
    k = cfg.horizon
    feet = np.array([legs[leg].foot_pos for leg in LEGS])
    x0 = np.zeros(N_STATE)
    x0[2] = yaw
    x0[3:6] = pos
    x0[12] = 9.81
    if x0_offset is not None:
        x0 = x0 + x0_offset
    x_ref = np.tile(x0, (k, 1))
    x_ref[:, 0:2] = 0.0
    x_ref[:, 2] = yaw
    x_ref[:, 5] = 0.5
    x_ref[:, 6:12] = 0.0
    x_ref[:, 9] = vx
    x_ref[:, 3] = pos[0] + vx * cfg.dt * np.arange(1, k + 1)
    r_feet = np.tile(feet - pos, (k, 1, 1))
    jac = np.array([legs[leg].jacobian for leg in LEGS])
    return MpcProblem(x0, x_ref, contact, r_feet, np.full((k, 2), foot_yaw), jac, yaw)


def reference_solve(h, f, c, lo, hi) -> np.ndarray:
    """High-accuracy interior-point solve of min 1/2 z'Hz + f'z s.t. lo <= Cz <= hi (clarabel)."""
    eq = lo == hi
    up = (~eq) & (hi < INF / 2)
    low = (~eq) & (lo > -INF / 2)
    g = np.vstack([c[up], -c[low]])
    hv = np.concatenate([hi[up], -lo[low]])
    z = qpsolvers.solve_qp(0.5 * (h + h.T), f, g, hv, c[eq], lo[eq], solver="clarabel",
                           tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    assert z is not None
    return z


def walking_contact(k: int) -> np.ndarray:
    contact = np.ones((k, 2), bool)
    contact[:5, 1] = False  # right foot in swing for the first 5 steps, then the left
    contact[5:, 0] = False
    return contact


CASES = {
    "stand": dict(contact=None, x0_offset=np.r_[0.02, -0.03, 0, 0, 0, -0.01, 0.1, 0, 0, 0.05, 0, 0, 0]),
    "walk": dict(contact="walk", x0_offset=np.r_[0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0.2, 0.1, 0, 0], vx=0.4),
    "walk_yawed": dict(contact="walk", x0_offset=None, yaw=0.8, foot_yaw=0.8, vx=0.3),
}


def build(home_legs, cfg, name):
    case = dict(CASES[name])
    k = cfg.horizon
    contact = np.ones((k, 2), bool) if case.pop("contact") is None else walking_contact(k)
    return make_problem(home_legs, cfg, contact, **case)


def violation(c, lo, hi, z) -> float:
    cz = c @ z
    return float(np.maximum(np.maximum(cz - hi, lo - cz), 0.0).max())


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("name", list(CASES))
def test_osqp_at_production_tolerance_matches_reference_cost(home_legs, model, name):
    """At the shipped eps (1e-5) OSQP's cost is within 1e-5 relative of the interior-point optimum and its
    constraint violation below 1e-3 (in scaled units: 0.1 N, 0.01 N m). The inputs themselves may differ by
    up to ~2 N along the QP's nearly flat directions (cond(H) ~ 3e8): compared at tight eps below."""
    cfg = MpcConfig(model=model)
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    h, f, c, lo, hi = mpc.qp_matrices(prob)
    z_ref = reference_solve(h, f, c, lo, hi)
    assert violation(c, lo, hi, z_ref) < 1e-8
    res = mpc.solve(prob)
    assert res.success, res.status
    z = res.inputs.reshape(-1) / mpc.scale
    cost = lambda z: 0.5 * z @ h @ z + f @ z  # noqa: E731
    assert abs(cost(z) - cost(z_ref)) <= 1e-5 * abs(cost(z_ref))
    assert violation(c, lo, hi, z) < 1e-3
    res2 = mpc.solve(prob)  # warm-started re-solve of the same data
    assert abs(cost(res2.inputs.reshape(-1) / mpc.scale) - cost(z_ref)) <= 1e-5 * abs(cost(z_ref))


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("name", list(CASES))
def test_osqp_tight_tolerance_matches_reference_inputs(home_legs, model, name):
    """With eps 1e-7 every input of the horizon is within 0.05 N (N m) of the reference solution."""
    cfg = MpcConfig(model=model, eps_abs=1e-7, eps_rel=1e-7, max_iter=20000)
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    z_ref = reference_solve(*mpc.qp_matrices(prob))
    res = mpc.solve(prob)
    assert res.success, res.status
    np.testing.assert_allclose(res.inputs, (z_ref * mpc.scale).reshape(cfg.horizon, mpc.nu), atol=0.05)


def check_constraints(cfg: MpcConfig, mpc: ConvexMpc, prob: MpcProblem, inputs: np.ndarray,
                      tol: float) -> None:
    nf = mpc.nf
    for step in range(cfg.horizon):
        for foot in range(2):
            u = inputs[step, foot * nf:(foot + 1) * nf]
            if not prob.contact[step, foot]:
                assert np.all(u == 0.0), f"swing foot input {u} at step {step}"
                continue
            yaw = prob.foot_yaw[step, foot]
            points = [u[0:3], u[3:6]] if cfg.model == 1 else [u[0:3]]
            for force in points:
                fl = rot_z(yaw).T @ force
                assert abs(fl[0]) <= cfg.mu * fl[2] + tol
                assert abs(fl[1]) <= cfg.mu * fl[2] + tol
                assert fl[2] <= cfg.fz_max + tol
            fz = sum(p[2] for p in points)
            assert cfg.fz_min - tol <= fz <= (2 if cfg.model == 1 else 1) * cfg.fz_max + tol
            w = wrench_map(mpc.spec, yaw) @ u
            m_local = rot_z(yaw).T @ w[3:]
            if cfg.model != 1:
                # centre of pressure x_c = -M_y / F_z within [-l_heel, l_toe]; yaw moment within friction
                assert -cfg.l_toe * fz - tol <= m_local[1] <= cfg.l_heel * fz + tol
                assert abs(m_local[2]) <= cfg.mu * (cfg.l_toe + cfg.l_heel) / 2 * fz + tol
            tau = -prob.leg_jacobians[foot].T @ w
            assert np.all(np.abs(tau) <= cfg.torque_limit + tol)


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("name", list(CASES))
def test_solution_satisfies_constraints_and_swing_is_zero(home_legs, model, name):
    cfg = MpcConfig(model=model)
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    res = mpc.solve(prob)
    assert res.success
    check_constraints(cfg, mpc, prob, res.inputs, tol=2e-3)
    assert np.all(np.isfinite(res.wrenches))
    if name != "stand":
        np.testing.assert_array_equal(res.wrenches[1], 0.0)  # right foot swings in the first step


def test_torque_limit_binds_when_tight(home_legs):
    """With a 2 N m limit the standing QP must redistribute: every stance torque within the limit."""
    cfg = MpcConfig(torque_limit=2.0)
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, "stand")
    h, f, c, lo, hi = mpc.qp_matrices(prob)
    z_ref = reference_solve(h, f, c, lo, hi)
    u_ref = (z_ref * mpc.scale).reshape(cfg.horizon, mpc.nu)
    taus = [-prob.leg_jacobians[ft].T @ wrench_map(mpc.spec, 0.0) @ u_ref[s, ft * 5:(ft + 1) * 5]
            for s in range(cfg.horizon) for ft in range(2)]
    assert np.max(np.abs(taus)) == pytest.approx(2.0, abs=1e-6)  # active
    res = mpc.solve(prob)
    assert res.success
    check_constraints(cfg, mpc, prob, res.inputs, tol=2e-3)


def test_standing_wrench_carries_the_weight(home_legs):
    cfg = MpcConfig()
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, "stand")
    prob.x0[:12] = np.r_[0, 0, 0, prob.x0[3:5], 0.5, np.zeros(6)]  # at rest on the reference
    res = mpc.solve(prob)
    assert res.success
    # at rest on the reference the first half of the horizon carries m g, shared by the two feet (the last
    # steps taper off: their inputs barely reach the state weights before the horizon ends)
    np.testing.assert_allclose(res.inputs[:5, [2, 7]].sum(axis=1), cfg.mass * 9.81, rtol=1e-2)
    np.testing.assert_allclose(res.wrenches[0, 2], res.wrenches[1, 2], rtol=1e-2)
    np.testing.assert_allclose(res.wrenches[:, :2], 0.0, atol=0.5)


# --- unconstrained: condensing, least squares and LQR ------------------------------------------------------

def step_matrices(mpc: ConvexMpc, prob: MpcProblem):
    cfg = mpc.cfg
    a_c = continuous_a(prob.yaw_avg)
    out = []
    for step in range(cfg.horizon):
        b_c = continuous_b(mpc.spec, cfg.mass, mpc.inertia, prob.yaw_avg, prob.r_feet[step],
                           prob.foot_yaw[step])
        out.append(discretize(a_c, b_c, cfg.dt))
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_condensed_prediction_matches_rollout(home_legs, name):
    cfg = MpcConfig()
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    prob.r_feet = prob.r_feet + np.random.default_rng(1).normal(scale=0.02, size=prob.r_feet.shape)
    a_qp, b_qp = mpc.condense(prob)
    u = np.random.default_rng(2).normal(scale=20.0, size=(cfg.horizon, mpc.nu))
    x_pred = (a_qp @ prob.x0 + b_qp @ u.reshape(-1)).reshape(cfg.horizon, N_STATE)
    x = prob.x0.copy()
    for step, (ad, bd) in enumerate(step_matrices(mpc, prob)):
        x = ad @ x + bd @ u[step]
        np.testing.assert_allclose(x_pred[step], x, rtol=1e-12, atol=1e-12)


def riccati_first_input(mpc: ConvexMpc, prob: MpcProblem) -> np.ndarray:
    """Finite-horizon tracking LQR, sum_{i=1..k} (x_i - y_i)'Q(x_i - y_i) + sum_{i=0..k-1} u_i'R u_i, by the
    backward Riccati recursion of V_i(x) = x'P_i x + 2 p_i'x with time-varying B_i."""
    cfg = mpc.cfg
    q = np.diag(mpc.q_diag[:N_STATE])
    r = np.eye(mpc.nu) * cfg.r_weight
    mats = step_matrices(mpc, prob)
    y = prob.x_ref
    p_mat = q.copy()
    p_vec = -q @ y[-1]
    for i in range(cfg.horizon - 1, -1, -1):
        a, b = mats[i]
        g = r + b.T @ p_mat @ b
        k_fb = np.linalg.solve(g, b.T @ p_mat @ a)
        k_ff = np.linalg.solve(g, b.T @ p_vec)
        if i == 0:
            return -k_fb @ prob.x0 - k_ff
        acl = a - b @ k_fb
        p_vec = -q @ y[i - 1] + acl.T @ p_vec
        p_mat = q + a.T @ p_mat @ acl
        p_mat = 0.5 * (p_mat + p_mat.T)
    raise AssertionError("unreachable")


@pytest.mark.parametrize("name", ["stand", "walk_yawed"])
def test_unconstrained_condensed_mpc_matches_lqr_and_least_squares(home_legs, name):
    cfg = MpcConfig(r_weight=1e-3)
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    prob.contact[:] = True  # the LQR has no swing constraint
    h, f, _, _, _ = mpc.qp_matrices(prob)
    u_qp = (np.linalg.solve(h, -f) * mpc.scale).reshape(cfg.horizon, mpc.nu)
    # weighted least squares on the stacked residual [M^1/2 (A x0 + B U - y); K^1/2 U]
    a_qp, b_qp = mpc.condense(prob)
    wq = np.sqrt(mpc.q_diag)
    lhs = np.vstack([wq[:, None] * b_qp, np.sqrt(mpc.r_diag)[:, None] * np.eye(mpc.n_var)])
    rhs = np.concatenate([-wq * (a_qp @ prob.x0 - prob.x_ref.reshape(-1)), np.zeros(mpc.n_var)])
    u_ls = np.linalg.lstsq(lhs, rhs, rcond=None)[0].reshape(cfg.horizon, mpc.nu)
    np.testing.assert_allclose(u_qp, u_ls, rtol=1e-6, atol=1e-6 * np.abs(u_ls).max())
    u0_lqr = riccati_first_input(mpc, prob)
    np.testing.assert_allclose(u_qp[0], u0_lqr, rtol=1e-6, atol=1e-6 * np.abs(u0_lqr).max())


# --- solver choice: DAQP (dense active set) against OSQP and the reference ---------------------------------

@pytest.mark.parametrize("name", ["stand", "walk", "walk_yawed"])
def test_daqp_and_osqp_match_reference(home_legs, name):
    """DAQP is exact up to round-off: within 1e-4 N (N m) of the tight interior-point reference on every
    input of the horizon; OSQP at tight eps within 0.05 N; the swing foot is exactly zero in both."""
    cfg = MpcConfig(solver="daqp")
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    z_ref = reference_solve(*mpc.qp_matrices(prob))
    u_ref = (z_ref * mpc.scale).reshape(cfg.horizon, mpc.nu)
    res = mpc.solve(prob)
    assert res.success and res.status == "optimal", res.status
    assert res.iterations >= 1 and 0.0 < res.solve_time_ms <= res.update_time_ms
    np.testing.assert_allclose(res.inputs, u_ref, atol=1e-4)
    osqp_res = ConvexMpc(MpcConfig(eps_abs=1e-7, eps_rel=1e-7, max_iter=20000)).solve(prob)
    assert osqp_res.success
    np.testing.assert_allclose(osqp_res.inputs, u_ref, atol=0.05)
    assert 0.0 < osqp_res.solve_time_ms <= osqp_res.update_time_ms
    h, f, c, lo, hi = mpc.qp_matrices(prob)
    z = res.inputs.reshape(-1) / mpc.scale
    assert res.cost == pytest.approx(0.5 * z @ h @ z + f @ z, rel=1e-9)
    check_constraints(cfg, mpc, prob, res.inputs, tol=1e-6)
    if name != "stand":
        swing = ~np.repeat(prob.contact, mpc.nf, axis=1)
        assert np.all(res.inputs[swing] == 0.0) and np.all(osqp_res.inputs[swing] == 0.0)
        np.testing.assert_array_equal(res.wrenches[1], 0.0)


def test_daqp_failure_goes_through_the_fallback(home_legs):
    """An infeasible QP (torque limit 1e-4 N m cannot carry F_z >= 1 N) is reported, not used: gravity
    shared by the stance feet."""
    cfg = MpcConfig(solver="daqp", torque_limit=1e-4)
    mpc = ConvexMpc(cfg)
    res = mpc.solve(build(home_legs, cfg, "stand"))
    assert not res.success and res.status != "optimal"
    assert np.isnan(res.cost) and np.all(np.isfinite(res.wrenches))
    np.testing.assert_allclose(res.wrenches[:, 2], cfg.mass * 9.81 / 2)


def test_invalid_solver_is_refused():
    with pytest.raises(ValueError, match="osqp|daqp"):
        MpcConfig(solver="qpoases")
    assert MpcConfig().solver == "daqp" and MpcConfig().r_weight == 1e-5 and not MpcConfig().polishing


@pytest.mark.parametrize("name", ["stand", "walk"])
def test_known_disturbance_enters_the_cost_as_in_a_rollout(home_legs, name):
    """With a known disturbance d (k, 13) the QP's cost 1/2 z'Hz + f'z equals, up to a constant, the tracking
    cost of the rollout x_(i+1) = A x_i + B_i u_i + d_i: checked on the difference between two input
    sequences, which removes the constant."""
    cfg = MpcConfig()
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    rng = np.random.default_rng(3)
    prob.disturbance = np.zeros((cfg.horizon, N_STATE))
    prob.disturbance[:, 6:9] = rng.normal(scale=2.0, size=(cfg.horizon, 3))  # rad/s per step
    h, f, _, _, _ = mpc.qp_matrices(prob)
    mats = step_matrices(mpc, prob)
    q = np.diag(mpc.q_diag[:N_STATE])

    def rollout_cost(u: np.ndarray) -> float:
        x, cost = prob.x0.copy(), float(u.reshape(-1) @ (mpc.r_diag * u.reshape(-1)))
        for step, (ad, bd) in enumerate(mats):
            x = ad @ x + bd @ u[step] + prob.disturbance[step]
            e = x - prob.x_ref[step]
            cost += float(e @ q @ e)
        return cost

    def qp_cost(u: np.ndarray) -> float:
        z = u.reshape(-1) / mpc.scale
        return float(0.5 * z @ h @ z + f @ z)

    u1, u2 = (rng.normal(scale=20.0, size=(cfg.horizon, mpc.nu)) for _ in range(2))
    np.testing.assert_allclose(qp_cost(u1) - qp_cost(u2), rollout_cost(u1) - rollout_cost(u2), rtol=1e-8)
    no_d = build(home_legs, cfg, name)
    assert not np.allclose(mpc.qp_matrices(no_d)[1], f)  # the disturbance does change the QP


# --- the non-condensed QP with OSQP (solver "osqp_sparse", biped_mpc.sparse_qp) ---------------------------

SPARSE_TIGHT = dict(eps_abs=1e-9, eps_rel=1e-9, max_iter=100000)


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("name", list(CASES))
def test_sparse_osqp_equals_the_condensed_optimum(home_legs, model, name):
    """At tight eps every input of the horizon is within 0.01 N (N m) of the condensed QP's exact optimum, and
    the states OSQP keeps as variables are the condensed prediction A_qp x0 + B_qp U of its inputs."""
    cfg = MpcConfig(model=model, solver="osqp_sparse", **SPARSE_TIGHT)
    prob = build(home_legs, cfg, name)
    exact = ConvexMpc(MpcConfig(model=model)).solve(prob)
    mpc = ConvexMpc(cfg)
    res = mpc.solve(prob)
    assert exact.success and res.success, res.status
    np.testing.assert_allclose(res.inputs, exact.inputs, atol=0.01)
    a_qp, b_qp = mpc.condense(prob)
    pred = (a_qp @ prob.x0 + b_qp @ res.inputs.reshape(-1)).reshape(cfg.horizon, N_STATE)
    np.testing.assert_allclose(res.predicted, pred, atol=1e-6)
    check_constraints(cfg, mpc, prob, res.inputs, tol=1e-4)
    if name != "stand":
        np.testing.assert_array_equal(res.wrenches[1], 0.0)  # the right foot swings in the first step


@pytest.mark.parametrize("name", list(CASES))
def test_predicted_states_are_the_condensed_prediction(home_legs, name):
    """ConvexMpc.predicted_states (the live view's predicted CoM path) steps x_(i+1) = A x_i + B_i u_i + d_i:
    the condensed X = A_qp x0 + B_qp U of eq. (20), plus the disturbance's accumulated increments."""
    cfg = MpcConfig()
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, name)
    res = mpc.solve(prob)
    assert res.success
    a_qp, b_qp = mpc.condense(prob)
    cond = (a_qp @ prob.x0 + b_qp @ res.inputs.reshape(-1)).reshape(cfg.horizon, N_STATE)
    np.testing.assert_allclose(mpc.predicted_states(prob, res.inputs), cond, rtol=1e-10, atol=1e-10)
    d = np.zeros((cfg.horizon, N_STATE))
    d[:, 6:9] = np.random.default_rng(4).normal(scale=2.0, size=(cfg.horizon, 3))
    prob.disturbance = d
    acc, shift = np.zeros(N_STATE), np.zeros_like(cond)
    for step in range(cfg.horizon):
        acc = a_qp[:N_STATE] @ acc + d[step]
        shift[step] = acc
    np.testing.assert_allclose(mpc.predicted_states(prob, res.inputs), cond + shift, rtol=1e-10, atol=1e-10)


# --- a lift-off inside a step (MpcProblem.contact_fraction, PlannerConfig.fractional_contact) ------------

def test_contact_fraction_of_one_changes_nothing(home_legs):
    """Shares of 1 for every stance foot-step give the same QP bounds and the same solution as None."""
    cfg = MpcConfig(solver="daqp")
    prob = build(home_legs, cfg, "walk")
    ref = ConvexMpc(cfg).solve(prob)
    prob.contact_fraction = prob.contact.astype(float)
    res = ConvexMpc(cfg).solve(prob)
    np.testing.assert_array_equal(res.inputs, ref.inputs)
    np.testing.assert_array_equal(res.wrenches, ref.wrenches)


@pytest.mark.parametrize("solver", ["daqp", "osqp", "osqp_sparse"])
def test_half_stance_step_scales_bounds_and_first_wrench(home_legs, solver):
    """Step 0 half in stance (a lift-off at its middle): its inputs are step averages bounded by half the
    F_z limit (and torques), the first-step wrenches handed to the low level are twice the average (applied
    until the lift-off), and the three solvers agree. A standing problem with a tight fz_max makes the bound
    bind."""
    cfg = MpcConfig(solver=solver, fz_max=80.0, eps_abs=1e-8, eps_rel=1e-8, max_iter=100000)
    mpc = ConvexMpc(cfg)
    prob = build(home_legs, cfg, "stand")
    prob.x0[11] = -0.5  # falling: the feet push as hard as allowed
    frac = np.ones((cfg.horizon, 2))
    frac[0] = 0.5
    prob.contact_fraction = frac
    res = mpc.solve(prob)
    assert res.success
    fz_avg = res.inputs[0, [2, mpc.nf + 2]]
    assert np.all(fz_avg <= 0.5 * cfg.fz_max + 1e-3) and fz_avg.max() > 0.5 * cfg.fz_max - 0.5
    np.testing.assert_allclose(res.wrenches[:, 2], 2 * fz_avg, rtol=1e-9)
    assert np.all(res.inputs[1:, [2, mpc.nf + 2]] <= cfg.fz_max + 1e-3)
    ref = ConvexMpc(MpcConfig(solver="daqp", fz_max=80.0)).solve(prob)
    np.testing.assert_allclose(res.inputs, ref.inputs, atol=0.05)
