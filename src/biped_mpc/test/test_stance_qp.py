"""The DAQP path (biped_mpc.stance_qp): its recursively built H and f against the condensed QP of qp_build
(the swing inputs removed), and its LDP solve against DAQP on the whole dense QP, for every model, with and
without the torque rows, the Jacobians and the disturbance, problem after problem on one instance."""

import daqp
import numpy as np
import pytest
from biped_mpc.dynamics import discrete_steps
from biped_mpc.mpc import INF, ConvexMpc, MpcConfig
from biped_mpc.stance_qp import DAQP_INF


def dense_daqp(h, f, c, lo, hi):
    """DAQP on the full scaled QP, as ConvexMpc called it before stance_qp: lo == hi rows as equalities."""
    keep = (lo > -INF / 2) | (hi < INF / 2)
    bl = np.where(lo[keep] > -INF / 2, lo[keep], -DAQP_INF)
    bu = np.where(hi[keep] < INF / 2, hi[keep], DAQP_INF)
    sense = np.where(lo[keep] == hi[keep], 5, 0).astype(np.intc)
    hs = np.ascontiguousarray(0.5 * (h + h.T))
    x, fval, flag, _ = daqp.solve(hs, f, np.ascontiguousarray(c[keep]), bu, bl, sense)
    assert flag == 1
    return np.asarray(x), fval


VARIANTS = [dict(), dict(jacobians=False), dict(disturbance=False), dict(yaw_zero=True)]


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("torque", [True, False])
def test_hessian_and_gradient_are_the_condensed_qps_on_the_stance_inputs(model, torque, random_problem):
    cfg = MpcConfig(model=model, torque_constraint=torque)
    mpc = ConvexMpc(cfg)
    sq = mpc._stance
    rng = np.random.default_rng(model * 2 + torque)
    for _ in range(2):
        for v in VARIANTS:
            prob = random_problem(rng, cfg.horizon, **v)
            h, f, _, _, _ = mpc.qp_matrices(prob)
            _, rz = sq.dynamics(prob.yaw_avg, prob.r_feet, prob.foot_yaw)
            free_s = sq.free_response(prob.x0, prob.disturbance)
            f_s = sq.gradient(free_s, prob.x_ref, rz)
            h_s = sq.hessian(rz, sq.pattern(np.ones((cfg.horizon, 2), bool), True))
            np.testing.assert_allclose(h_s, h, rtol=1e-10, atol=1e-10 * np.abs(h).max())
            np.testing.assert_allclose(f_s, f, rtol=1e-10, atol=1e-10 * np.abs(f).max())
            # the free response is the condensed A_qp x0 + D
            a_qp, _ = mpc.condense(prob)
            free = a_qp @ prob.x0
            if prob.disturbance is not None:
                acc = np.zeros(13)
                for i, d in enumerate(prob.disturbance):
                    acc = a_qp[:13] @ acc + d
                    free[i * 13:(i + 1) * 13] += acc
            np.testing.assert_allclose(free_s.reshape(-1), free, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("torque", [True, False])
def test_ldp_solve_equals_daqp_on_the_whole_qp(model, torque, random_problem):
    """The stance-only LDP gives DAQP's optimum of the full QP within 1e-6 N (N m) on every input, the same
    cost, exact zeros for the swing feet, and the same answer from a fresh instance (no state between
    ticks)."""
    cfg = MpcConfig(model=model, torque_constraint=torque)
    mpc = ConvexMpc(cfg)
    rng = np.random.default_rng(10 + model * 2 + torque)
    for _ in range(2):
        for v in VARIANTS:
            prob = random_problem(rng, cfg.horizon, **v)
            h, f, c, lo, hi = mpc.qp_matrices(prob)
            z_ref, f_ref = dense_daqp(h, f, c, lo, hi)
            res = mpc.solve(prob)
            assert res.success, res.status
            np.testing.assert_allclose(res.inputs.reshape(-1), z_ref * mpc.scale, atol=1e-6)
            assert res.cost == pytest.approx(f_ref, rel=1e-8, abs=1e-8)
            assert np.all(res.inputs[~np.repeat(prob.contact, mpc.nf, axis=1)] == 0.0)
            np.testing.assert_allclose(res.wrenches, mpc.first_step_wrenches(res.inputs[0], prob.foot_yaw[0]),
                                       rtol=1e-14, atol=1e-12)
    fresh = ConvexMpc(cfg).solve(prob)
    np.testing.assert_array_equal(fresh.inputs, res.inputs)


def test_no_stance_foot_gives_zero_inputs(random_problem):
    cfg = MpcConfig()
    prob = random_problem(np.random.default_rng(3), cfg.horizon)
    prob.contact[:] = False
    res = ConvexMpc(cfg).solve(prob)
    assert res.success and np.all(res.inputs == 0.0) and np.all(res.wrenches == 0.0)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_sparse_qps_dynamics_by_structure_equal_discrete_steps(model, random_problem):
    """osqp_sparse's A_d and B_d S (written into its values buffer from the model's structure) against
    dynamics.discrete_steps."""
    cfg = MpcConfig(model=model, solver="osqp_sparse")
    mpc = ConvexMpc(cfg)
    sq = mpc._sparse
    prob = random_problem(np.random.default_rng(model), cfg.horizon)
    sq._dynamics(prob.yaw_avg, prob.r_feet, prob.foot_yaw)
    a_d, b_d = discrete_steps(mpc.spec, cfg.mass, mpc.inertia, prob.yaw_avg, prob.r_feet, prob.foot_yaw,
                              cfg.dt)
    np.testing.assert_allclose(-sq._vals_a.reshape(13, 13), a_d, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(-sq._vals_b.reshape(b_d.shape), b_d * mpc.scale[:mpc.nu], rtol=1e-12,
                               atol=1e-15)
