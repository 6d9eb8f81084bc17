"""The MPC's QP data, built incrementally: the structure once, then only what changes between ticks.

Fixed between ticks (set up once): the horizon, the model, which constraint rows exist and their order, the
rows that do not depend on the problem (centre of pressure, torsion, u = 0 of a swing foot), the bounds of a
stance and of a swing foot, the zero blocks of B_qp and of the block-diagonal constraint matrix, the weights
and the variable scaling. Per tick (ConvexMpc.solve): the discretised dynamics of every step in one pass
(dynamics.discrete_steps), the condensed A_qp, B_qp of eq. (20) by block diagonals (k products instead of
k (k + 1) / 2), H and f of eq. (24)-(25), and the friction / F_z rows (foot yaws) and joint-torque rows (leg
Jacobians) of every foot and step as stacks. Every entry is computed with the same floating-point operations
in the same order as the one-step-at-a-time construction (kept in src/biped_mpc/test/test_qp_build.py as the
reference it is checked against, bit for bit).

Shapes: k horizon steps, n_f inputs per foot, n_u = 2 n_f, n = k n_u variables, 2k feet-steps of r rows each
(m = 2 k r constraint rows); the variables are scaled (z = U / scale), the rows are in the feet-step order
(step 0 left, step 0 right, step 1 left, ...).
"""

from __future__ import annotations

import numpy as np
from biped_core.arrays import BoolArray, FloatArray
from numpy.lib.stride_tricks import as_strided

from biped_mpc.dynamics import N_STATE, ModelSpec, discrete_steps, rot_z_stack, wrench_maps

INF = 1e20  # a free side of a constraint row


class FootConstraints:
    """The constraint rows of one foot at one step on its n_f inputs (eq. (16)-(19)), for stacks of feet.

    Row order (r rows): friction and F_z of each contact point (eq. (17)-(18), yaw-dependent); model 1 the
    total F_z, models 2/3 the centre of pressure and the torsion (and model 2 M_x) (constant); the joint
    torques tau = -J^T W u (eq. (19), (26); if cfg.torque_constraint); u = 0 of a swing foot (eq. (16)).
    A stance foot has the bounds of each row and a free u = 0 row; a swing foot only the u = 0 rows."""

    def __init__(self, mu: float, fz_min: float, fz_max: float, l_toe: float, l_heel: float,
                 torque_limit: float, torque_constraint: bool, spec: ModelSpec) -> None:
        self.spec, self.mu, self.torque_limit = spec, mu, torque_limit
        self.torque_constraint = torque_constraint
        self.nf = nf = spec.inputs_per_foot
        self.points = 2 if spec.model == 1 else 1
        self.n_force = 5 * self.points
        const: list[FloatArray] = []
        c_lo: list[float] = []
        c_hi: list[float] = []
        f_lo: list[float] = []
        f_hi: list[float] = []
        for _ in range(self.points):  # the friction pyramid and F_z of each point
            f_lo += [-INF, 0.0, -INF, 0.0, 0.0 if spec.model == 1 else fz_min]
            f_hi += [0.0, INF, 0.0, INF, fz_max]
        if spec.model == 1:
            total = np.zeros(nf)
            total[2] = total[5] = 1.0
            const.append(total)
            c_lo.append(fz_min)
            c_hi.append(2 * fz_max)
        else:
            fz = np.zeros(nf)
            fz[2] = 1.0
            m_local = np.zeros((3, nf))
            if spec.model == 3:
                m_local[1, 3] = 1.0
                m_local[2, 4] = 1.0
            else:
                m_local[:, 3:] = np.eye(3)
            my, mz = m_local[1], m_local[2]
            mu_t = mu * (l_toe + l_heel) / 2.0
            const += [my + l_toe * fz, my - l_heel * fz, mz - mu_t * fz, mz + mu_t * fz]
            c_lo += [0.0, -INF, -INF, 0.0]
            c_hi += [INF, 0.0, 0.0, INF]
            if spec.model == 2:
                mx = m_local[0]
                const += [mx - l_heel * fz, mx + l_heel * fz]
                c_lo += [-INF, 0.0]
                c_hi += [0.0, INF]
        self.n_const = len(const)
        self.n_torque = 5 if torque_constraint else 0
        self.t0 = self.n_force + self.n_const  # first torque row
        self.rows = self.t0 + self.n_torque + nf
        self.template = np.zeros((self.rows, nf))  # the constant rows in place, zeros elsewhere
        self.template[self.n_force:self.t0] = np.array(const).reshape(-1, nf)
        self.template[self.t0 + self.n_torque:] = np.eye(nf)
        n_add = self.t0 + self.n_torque
        lo_st = np.array(f_lo + c_lo + [-torque_limit] * self.n_torque + [-INF] * nf)
        hi_st = np.array(f_hi + c_hi + [torque_limit] * self.n_torque + [INF] * nf)
        lo_sw = np.array([-INF] * n_add + [0.0] * nf)
        hi_sw = np.array([INF] * n_add + [0.0] * nf)
        no_jac_lo, no_jac_hi = lo_st.copy(), hi_st.copy()  # no Jacobians: the torque rows are free (zero)
        no_jac_lo[self.t0:n_add] = -INF
        no_jac_hi[self.t0:n_add] = INF
        # [has Jacobians][stance] -> (lo, hi) of the r rows
        self._bounds = {(True, True): (lo_st, hi_st), (True, False): (lo_sw, hi_sw),
                        (False, True): (no_jac_lo, no_jac_hi), (False, False): (lo_sw, hi_sw)}

    def fill(self, out: FloatArray, foot_yaw: FloatArray, jac: FloatArray | None,
             w_maps: FloatArray | None = None) -> None:
        """Write the problem-dependent rows into out (K, r, n_f) (its constant rows as self.template) for
        K feet with yaws foot_yaw (K,) rad and Jacobians jac (K, 6, 5) (None: no torque bound); w_maps
        (K, 6, n_f), if given, are wrench_maps(spec, foot_yaw) (the same values, computed by the caller)."""
        mu, nf = self.mu, self.nf
        rz_t = rot_z_stack(foot_yaw).transpose(0, 2, 1)  # force in the foot yaw frame
        for p in range(self.points):
            e = np.zeros((foot_yaw.shape[0], 3, nf))
            e[:, :, 3 * p:3 * p + 3] = rz_t
            fx, fy, fz = e[:, 0], e[:, 1], e[:, 2]
            r0 = 5 * p
            out[:, r0] = fx - mu * fz
            out[:, r0 + 1] = fx + mu * fz
            out[:, r0 + 2] = fy - mu * fz
            out[:, r0 + 3] = fy + mu * fz
            out[:, r0 + 4] = fz
        if self.torque_constraint:
            if jac is None:
                out[:, self.t0:self.t0 + 5] = 0.0
            else:  # tau = -J^T W u (eq. (26))
                w = wrench_maps(self.spec, foot_yaw) if w_maps is None else w_maps
                out[:, self.t0:self.t0 + 5] = -(jac.transpose(0, 2, 1) @ w)

    def bounds(self, stance: BoolArray, has_jac: bool) -> tuple[FloatArray, FloatArray]:
        """(lo, hi), each (K r,), of K feet with the stance flags stance (K,)."""
        lo_st, hi_st = self._bounds[(has_jac, True)]
        lo_sw, hi_sw = self._bounds[(has_jac, False)]
        st = stance[:, None]
        return np.where(st, lo_st, lo_sw).reshape(-1), np.where(st, hi_st, hi_sw).reshape(-1)


def block_diagonal_view(a: FloatArray, n_blocks: int, rows: int, cols: int, first_row: int = 0,
                        first_col: int = 0) -> FloatArray:
    """A writable (n_blocks, rows, cols) view of the blocks of C-contiguous a (M, N) that start at
    (first_row + b rows, first_col + b cols), b < n_blocks (a block (sub)diagonal)."""
    n = a.shape[1]
    s = a.itemsize
    start = a.reshape(-1)[first_row * n + first_col:]
    view: FloatArray = as_strided(start, shape=(n_blocks, rows, cols),
                                  strides=(s * (rows * n + cols), s * n, s))
    return view


class CondensedQp:
    """The condensed QP of eq. (20)-(25) for one ConvexMpc: buffers and fixed structure set up once,
    `build` fills in a problem. The arrays it returns are its own and are overwritten by the next call."""

    def __init__(self, horizon: int, dt: float, mass: float, inertia: FloatArray, q_diag: FloatArray,
                 r_diag: FloatArray, scale: FloatArray, feet: FootConstraints) -> None:
        self.k, self.dt, self.mass, self.inertia = horizon, dt, mass, inertia
        self.spec, self.feet = feet.spec, feet
        self.nf = feet.nf
        self.nu = 2 * self.nf
        k, n, nu = horizon, N_STATE, self.nu
        self.n_var = k * nu
        self.n_con = 2 * k * feet.rows
        self.q_diag, self.scale = q_diag, scale
        self.r_mat = np.diag(r_diag)
        self.scale_outer = np.outer(scale, scale)
        self.scale_f = scale[:self.nf]
        self.a_qp = np.zeros((n * k, n))
        self.b_qp = np.zeros((n * k, self.n_var))
        self._b_diag = [block_diagonal_view(self.b_qp, k - m, n, nu, first_row=m * n) for m in range(k)]
        self.rows = np.tile(feet.template, (2 * k, 1, 1))  # (2k, r, n_f) unscaled rows
        self.c = np.zeros((self.n_con, self.n_var))  # scaled, block diagonal
        self._c_blocks = block_diagonal_view(self.c, 2 * k, feet.rows, self.nf)

    def condense(self, yaw_avg: float, r_feet: FloatArray, foot_yaw: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
        """A_qp (13k, 13) and B_qp (13k, n) of eq. (20), block (i, j) of B_qp = A_d^(i-j) B_j (j <= i),
        filled by block diagonals: diagonal m + 1 = A_d times diagonal m."""
        a_d, b_d = discrete_steps(self.spec, self.mass, self.inertia, yaw_avg, r_feet, foot_yaw, self.dt)
        k, n, nu = self.k, N_STATE, self.nu
        power = np.eye(n)
        for step in range(k):
            power = a_d @ power
            self.a_qp[step * n:(step + 1) * n] = power
        block = b_d.transpose(1, 0, 2).reshape(n, k * nu)  # [B_0 .. B_(k-1)]: diagonal 0
        for m in range(k):
            self._b_diag[m][...] = block.reshape(n, k - m, nu).transpose(1, 0, 2)
            if m + 1 < k:
                block = a_d @ block[:, :(k - m - 1) * nu]
        return self.a_qp, self.b_qp

    def build(self, x0: FloatArray, x_ref: FloatArray, contact: BoolArray, r_feet: FloatArray,
              foot_yaw: FloatArray, leg_jacobians: FloatArray | None, yaw_avg: float,
              disturbance: FloatArray | None
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Scaled H (n, n), f (n,), C (m, n), lower (m,), upper (m,) of eq. (21)-(25) (MpcProblem's fields;
        see ConvexMpc.qp_matrices)."""
        a_qp, b_qp = self.condense(yaw_avg, r_feet, foot_yaw)
        y = x_ref.reshape(-1)
        bq = b_qp * self.q_diag[:, None]
        h = 2.0 * (b_qp.T @ bq + self.r_mat)  # eq. (24)
        free = a_qp @ x0  # the prediction without inputs (eq. (20)) ...
        if disturbance is not None:  # ... plus the known increments, D_i = A D_(i-1) + d_i
            a_d = a_qp[:N_STATE]
            d_acc = np.zeros(N_STATE)
            for step, d in enumerate(np.asarray(disturbance, float)):
                d_acc = a_d @ d_acc + d
                free[step * N_STATE:(step + 1) * N_STATE] += d_acc
        f = 2.0 * bq.T @ (free - y)  # eq. (25)
        lo, hi = self.constraints(foot_yaw, leg_jacobians, contact)
        return h * self.scale_outer, f * self.scale, self.c, lo, hi

    def constraints(self, foot_yaw: FloatArray, leg_jacobians: FloatArray | None, contact: BoolArray
                    ) -> tuple[FloatArray, FloatArray]:
        """Fill self.c (m, n), the scaled block-diagonal constraint matrix; return its (lo, hi)."""
        k = self.k
        jac = None if leg_jacobians is None else np.tile(leg_jacobians, (k, 1, 1))
        self.feet.fill(self.rows, foot_yaw.reshape(-1), jac)
        self._c_blocks[...] = self.rows * self.scale_f
        return self.feet.bounds(np.asarray(contact, bool).reshape(-1), leg_jacobians is not None)
