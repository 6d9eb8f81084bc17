"""The incremental QP build (biped_mpc.qp_build) against the from-scratch, one-step-at-a-time construction it
replaced (kept here as the reference): bit for bit, for every model, with and without the torque rows, the
disturbance and the Jacobians, and after the builder has served other problems (no state leaks between ticks).
And the sparse (non-condensed) OSQP formulation on sequences of such problems against the condensed optimum.
"""

import numpy as np
import pytest
from biped_mpc.dynamics import N_STATE, continuous_a, continuous_b, discretize, rot_z, wrench_map
from biped_mpc.mpc import INF, ConvexMpc, MpcConfig, MpcProblem


def reference_foot_rows(mpc: ConvexMpc, yaw: float, jac, stance: bool):
    """The constraint rows of one foot as the original ConvexMpc._foot_rows built them."""
    cfg, nf = mpc.cfg, mpc.nf
    rz_t = rot_z(yaw).T
    rows, lo, hi = [], [], []

    def add(row, low, high):
        rows.append(row)
        lo.append(low if stance else -INF)
        hi.append(high if stance else INF)

    def force_rows(sel, fz_low):
        e = np.zeros((3, nf))
        e[:, sel] = rz_t
        fx, fy, fz = e
        for comp in (fx, fy):
            add(comp - cfg.mu * fz, -INF, 0.0)
            add(comp + cfg.mu * fz, 0.0, INF)
        add(fz, fz_low, cfg.fz_max)

    if cfg.model == 1:
        force_rows(slice(0, 3), 0.0)
        force_rows(slice(3, 6), 0.0)
        total = np.zeros(nf)
        total[2] = total[5] = 1.0
        add(total, cfg.fz_min, 2 * cfg.fz_max)
    else:
        force_rows(slice(0, 3), cfg.fz_min)
        fz = np.zeros(nf)
        fz[2] = 1.0
        m_local = np.zeros((3, nf))
        if cfg.model == 3:
            m_local[1, 3] = 1.0
            m_local[2, 4] = 1.0
        else:
            m_local[:, 3:] = np.eye(3)
        my, mz = m_local[1], m_local[2]
        add(my + cfg.l_toe * fz, 0.0, INF)
        add(my - cfg.l_heel * fz, -INF, 0.0)
        mu_t = cfg.mu * (cfg.l_toe + cfg.l_heel) / 2.0
        add(mz - mu_t * fz, -INF, 0.0)
        add(mz + mu_t * fz, 0.0, INF)
        if cfg.model == 2:
            mx = m_local[0]
            add(mx - cfg.l_heel * fz, -INF, 0.0)
            add(mx + cfg.l_heel * fz, 0.0, INF)
    if cfg.torque_constraint:
        w = wrench_map(mpc.spec, yaw)
        tau_map = -(jac.T @ w) if jac is not None else np.zeros((5, nf))
        lim = cfg.torque_limit if jac is not None else INF
        for r in tau_map:
            add(r, -lim, lim)
    for i in range(nf):
        e = np.zeros(nf)
        e[i] = 1.0
        rows.append(e)
        lo.append(-INF if stance else 0.0)
        hi.append(INF if stance else 0.0)
    return np.array(rows), np.array(lo), np.array(hi)


def reference_qp(mpc: ConvexMpc, prob: MpcProblem):
    """(A_qp, B_qp, H, f, C, lo, hi) built from scratch as the original ConvexMpc.condense/qp_matrices did."""
    cfg = mpc.cfg
    k, n, nf, nu = cfg.horizon, N_STATE, mpc.nf, mpc.nu
    a_c = continuous_a(prob.yaw_avg)
    a_qp = np.zeros((n * k, n))
    b_qp = np.zeros((n * k, mpc.n_var))
    b_steps = []
    for step in range(k):
        b_c = continuous_b(mpc.spec, cfg.mass, mpc.inertia, prob.yaw_avg, prob.r_feet[step],
                           prob.foot_yaw[step])
        a_d, b_d = discretize(a_c, b_c, cfg.dt)
        b_steps.append(b_d)
    power = np.eye(n)
    for step in range(k):
        power = a_d @ power
        a_qp[step * n:(step + 1) * n] = power
    for j in range(k):
        block = b_steps[j]
        for i in range(j, k):
            b_qp[i * n:(i + 1) * n, j * nu:(j + 1) * nu] = block
            block = a_d @ block
    y = prob.x_ref.reshape(-1)
    bq = b_qp * mpc.q_diag[:, None]
    h = 2.0 * (b_qp.T @ bq + np.diag(mpc.r_diag))
    free = a_qp @ prob.x0
    if prob.disturbance is not None:
        a_1 = a_qp[:n]
        d_acc = np.zeros(n)
        for step, d in enumerate(np.asarray(prob.disturbance, float)):
            d_acc = a_1 @ d_acc + d
            free[step * n:(step + 1) * n] += d_acc
    f = 2.0 * bq.T @ (free - y)
    rpf = mpc._rows_per_foot
    c = np.zeros((mpc.n_con, mpc.n_var))
    lo = np.empty(mpc.n_con)
    hi = np.empty(mpc.n_con)
    for step in range(k):
        for foot in range(2):
            jac = None if prob.leg_jacobians is None else prob.leg_jacobians[foot]
            stance = bool(prob.contact[step, foot])
            rows, l_, h_ = reference_foot_rows(mpc, prob.foot_yaw[step, foot], jac, stance)
            r0 = (step * 2 + foot) * rpf
            c0 = step * nu + foot * nf
            c[r0:r0 + rpf, c0:c0 + nf] = rows
            lo[r0:r0 + rpf] = l_
            hi[r0:r0 + rpf] = h_
    s = mpc.scale
    return a_qp, b_qp, h * np.outer(s, s), f * s, c * s[None, :], lo, hi


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("torque", [True, False])
@pytest.mark.parametrize("horizon", [10, 4])
def test_incremental_build_equals_the_from_scratch_build_bit_for_bit(model, torque, horizon, random_problem):
    cfg = MpcConfig(model=model, torque_constraint=torque, horizon=horizon)
    mpc = ConvexMpc(cfg)
    rng = np.random.default_rng(model * 10 + horizon + torque)
    variants = [dict(), dict(jacobians=False), dict(disturbance=False), dict(yaw_zero=True)]
    for rep in range(3):  # the same builder serving problem after problem
        for v in variants:
            prob = random_problem(rng, horizon, **v)
            ref = reference_qp(mpc, prob)
            got = (*mpc.condense(prob), *mpc.qp_matrices(prob))
            for name, r, g in zip(("A_qp", "B_qp", "H", "f", "C", "lo", "hi"), ref, got, strict=True):
                assert r.shape == g.shape, name
                np.testing.assert_array_equal(g, r, err_msg=f"{name} (rep {rep}, {v})")
    fresh = ConvexMpc(cfg)  # a fresh builder gives the same as the one that served other problems
    for r, g in zip(mpc.qp_matrices(prob), fresh.qp_matrices(prob), strict=True):
        np.testing.assert_array_equal(r, g)


def test_qp_matrices_returns_copies_the_next_build_does_not_overwrite(random_problem):
    cfg = MpcConfig()
    mpc = ConvexMpc(cfg)
    rng = np.random.default_rng(5)
    p1, p2 = random_problem(rng, cfg.horizon), random_problem(rng, cfg.horizon)
    first = [a.copy() for a in mpc.qp_matrices(p1)]
    kept = mpc.qp_matrices(p1)
    mpc.qp_matrices(p2)
    mpc.solve(p2)
    for a, b in zip(first, kept, strict=True):
        np.testing.assert_array_equal(a, b)


# --- the sparse (non-condensed) QP on such problems, set up once and warm-started -------------------------

SPARSE_TIGHT = dict(eps_abs=1e-9, eps_rel=1e-9, max_iter=100000)


@pytest.mark.parametrize("model", [1, 3])
def test_sparse_osqp_warm_started_sequence_matches_the_condensed_qp(model, random_problem):
    """Set up once, then a sequence of changing problems (random contact tables, yaws, Jacobians and known
    disturbances, as the planner gives them): each warm-started solve agrees with the exact condensed
    optimum; at the shipped eps (1e-5) its cost is within 1e-4 relative of the optimum's."""
    rng = np.random.default_rng(7)
    tight = ConvexMpc(MpcConfig(model=model, solver="osqp_sparse", **SPARSE_TIGHT))
    shipped = ConvexMpc(MpcConfig(model=model, solver="osqp_sparse"))
    exact = ConvexMpc(MpcConfig(model=model))
    for _ in range(8):
        prob = random_problem(rng, 10)
        ref = exact.solve(prob)
        assert ref.success
        res = tight.solve(prob)
        assert res.success, res.status
        np.testing.assert_allclose(res.inputs, ref.inputs, atol=0.01)
        h, f, _, _, _ = exact.qp_matrices(prob)
        z_ref = ref.inputs.reshape(-1) / exact.scale
        fast = shipped.solve(prob)
        assert fast.success, fast.status
        z = fast.inputs.reshape(-1) / exact.scale
        c_ref, c_fast = 0.5 * z_ref @ h @ z_ref + f @ z_ref, 0.5 * z @ h @ z + f @ z
        assert abs(c_fast - c_ref) <= 1e-4 * abs(c_ref)
        swing = ~np.repeat(prob.contact, exact.nf, axis=1)
        assert np.all(fast.inputs[swing] == 0.0)
