"""The DAQP path of the MPC: the condensed QP over the stance feet's inputs only, built by recursions and
handed to DAQP as a least-distance problem (LDP).

Same optimum as the condensed QP of qp_build.CondensedQp (eq. (20)-(25)), computed with less work:
- **Swing inputs eliminated.** A swing foot's inputs are fixed at 0 (eq. (16)), so its variables and rows
  leave the QP: n_s = n_f x (stance feet-steps) variables (50 of 100 while walking), only the stance rows.
- **The discretised model by its structure.** A_c^2 B_c = 0 (B_c acts on omega and v only, and nothing in
  A_c reads Theta or p), so B_d = B_c dt + A_c B_c dt^2/2: with B_w = I_G^-1 ([r]x W_F + W_M) (3, n_f) and
  B_v = W_F / m (constant), B_d = [R_z^T B_w dt^2/2; B_v dt^2/2; B_w dt; B_v dt; 0] (eq. (9), (12)).
- **H and f by recursions** instead of the dense B_qp^T Q B_qp: block row l of B_qp, [A^l B_0 .. B_l] with
  the free response A^(l+1) x0 + D_l as an extra column, is A times row l - 1 plus B_l (one product per step);
  W_l = Q + A^T W_(l+1) A (W_(k-1) = Q) gives the lower block row l of H = B^T Q B as (W_l B_l)^T times row
  l; f = 2 B_qp^T Q (free - y) as one product (eq. (24)-(25)).
- **The LDP transform by the rows' sparsity.** H = L L^T (LAPACK), u = L^T z + v with v = L^-1 f turns the
  QP into min 1/2 |u|^2 s.t. lo + M v <= M u <= hi + M v, M = C L^-T; each foot-step's rows C_s (r, n_f)
  touch only its n_f variables, so M is one stacked product C_s L^-T[cols_s] (DAQP's own transform
  multiplies the dense C by L^-T: m n^2 / 2 instead of m n_f n). DAQP solves the LDP (H = None, f = None);
  z = L^-T (u - v).

Every change is a reordering of exact arithmetic (the results agree with CondensedQp's H, f, C to round-off:
src/biped_mpc/test/test_stance_qp.py). Shapes as in qp_build: k steps, n_f inputs per foot, n_u = 2 n_f,
rows of a foot-step in FootConstraints order; variables scaled (z = U / scale).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from biped_core.arrays import BoolArray, FloatArray, IntArray
from scipy.linalg.lapack import dtrtri

from biped_mpc.dynamics import N_STATE, skew_stack, wrench_maps
from biped_mpc.qp_build import INF, FootConstraints, block_diagonal_view

DAQP_INF = 1e30  # DAQP's own infinity
# DAQP exit flags (daqp/include/constants.h)
DAQP_STATUS = {2: "soft_optimal", 1: "optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
               -4: "iteration_limit", -5: "nonconvex", -6: "overdetermined_initial"}


@dataclass
class StanceSolution:
    """One solve: z (k n_u,) scaled inputs (0 for swing feet) or None; cost of the scaled QP (1/2 z'Hz + f'z);
    DAQP's status and iterations; solve_s s wall of the QP part (factorisation, LDP transform, daqp.solve);
    w_maps (k, 2, 6, n_f) the wrench maps of the problem's foot yaws (wrenches = W u)."""

    z: FloatArray | None
    cost: float
    status: str
    iterations: int
    solve_s: float
    w_maps: FloatArray


class StanceQp:
    """The condensed MPC QP of one horizon, model and weight set, over the stance inputs (module docstring).
    Buffers and fixed structure are set up once; `solve` fills in and solves one problem."""

    def __init__(self, horizon: int, dt: float, mass: float, inertia: FloatArray, q_diag: FloatArray,
                 r_diag: FloatArray, scale: FloatArray, feet: FootConstraints) -> None:
        self.k, self.dt, self.mass = horizon, dt, mass
        self.inv_inertia_b = np.diag(1.0 / np.diag(inertia))  # body frame, diagonal
        self.spec, self.feet, self.nf = feet.spec, feet, feet.nf
        k, n, nf = horizon, N_STATE, feet.nf
        self.nu = nu = 2 * nf
        self.q = q_diag[:n].copy()  # one step's state weights (the same every step)
        self.q_all = q_diag
        self.h_diag = 2.0 * r_diag * scale**2  # 2 R S^2, the input weight of the scaled H
        self.scale, self.scale_f = scale, scale[:nf]
        # A_d = I + A_c dt + A_c^2 dt^2/2: constant but for its Theta-omega block R_z(yaw)^T dt
        a_d = np.eye(n)
        a_d[3:6, 9:12] = np.eye(3) * dt
        a_d[11, 12] = -dt
        a_d[5, 12] = -dt * dt / 2.0
        self.a_d = a_d
        w_f = wrench_maps(self.spec, np.zeros(1))[0, :3]  # (3, n_f): the force part, yaw-free
        self.w_f = w_f
        self.b_v = w_f / mass  # (3, n_f) v rows of B_c
        self.b_d = np.zeros((k, 2, n, nf))  # B_d of every step and foot, scaled columns
        self.b_d[:, :, 3:6] = self.b_v * (dt * dt / 2.0) * self.scale_f
        self.b_d[:, :, 9:12] = self.b_v * dt * self.scale_f
        # the rows of B_qp with the free response in front: (k 13, 1 + k n_u), block (l, j) at
        # (13 l, 1 + n_u j) = A^(l-j) B_j for j <= l; above the block diagonal it stays 0
        self.rows = np.zeros((k * n, 1 + k * nu))
        self._b_diag = block_diagonal_view(self.rows, k, n, nu, 0, 1)
        self.w = np.zeros((k, n, n))
        self.h = np.zeros((k * nu, k * nu))  # lower triangle of the scaled H (the upper stays 0)
        self._h_diag_view = np.einsum("ii->i", self.h)
        self.foot_rows = np.tile(feet.template, (2 * k, 1, 1))  # (2k, r, n_f) unscaled
        self.var_index = np.arange(k * nu).reshape(2 * k, nf)  # the variables of each foot-step
        self.foot_of = np.tile([0, 1], k)  # the foot of each foot-step
        # a stance foot-step's rows and bounds, DAQP's infinity on free sides, with / without the torque rows
        self._stance_bounds = {}
        for has_jac in (True, False):
            n_rows = feet.t0 + (feet.n_torque if has_jac else 0)
            lo, hi = feet.bounds(np.ones(1, bool), has_jac)
            self._stance_bounds[has_jac] = (n_rows, np.where(lo > -INF / 2, lo, -DAQP_INF)[:n_rows],
                                            np.where(hi < INF / 2, hi, DAQP_INF)[:n_rows])

    def dynamics(self, yaw_avg: float, r_feet: FloatArray, foot_yaw: FloatArray) -> FloatArray:
        """A_d (13, 13) of yaw_avg rad, and self.b_d (k, 2, 13, n_f) filled (columns scaled) for r_feet
        (k, 2, 3) m and foot_yaw (k, 2) rad; returns the wrench maps (k, 2, 6, n_f)."""
        c, s = np.cos(yaw_avg), np.sin(yaw_avg)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        inv_i = rz @ self.inv_inertia_b @ rz.T  # I_G^-1 (eq. (10))
        dt = self.dt
        self.a_d[0:3, 6:9] = rz.T * dt
        w = wrench_maps(self.spec, foot_yaw)  # (k, 2, 6, n_f)
        b_w = inv_i @ (skew_stack(r_feet) @ self.w_f + w[..., 3:, :])  # (k, 2, 3, n_f)
        b_w *= self.scale_f
        self.b_d[:, :, 6:9] = b_w * dt
        self.b_d[:, :, 0:3] = (rz.T * (dt * dt / 2.0)) @ b_w
        return w

    def solve(self, x0: FloatArray, x_ref: FloatArray, contact: BoolArray, r_feet: FloatArray,
              foot_yaw: FloatArray, leg_jacobians: FloatArray | None, yaw_avg: float,
              disturbance: FloatArray | None) -> StanceSolution:
        """Build and solve one MPC problem (MpcProblem's fields) with DAQP."""
        w_maps = self.dynamics(yaw_avg, r_feet, foot_yaw)
        self.prediction(x0, disturbance)
        f = self.gradient(x_ref)
        self.hessian()
        stance = np.flatnonzero(np.asarray(contact, bool).reshape(-1))
        if stance.size == 0:  # no foot on the ground over the horizon: nothing to choose
            return StanceSolution(np.zeros(self.k * self.nu), 0.0, "optimal", 0, 0.0, w_maps)
        c_s, lo, hi = self.stance_rows(stance, foot_yaw, leg_jacobians)
        z, cost, status, iters, solve_s = self.solve_ldp(stance, f, c_s, lo, hi)
        return StanceSolution(z, cost, status, iters, solve_s, w_maps)

    def prediction(self, x0: FloatArray, disturbance: FloatArray | None) -> None:
        """Fill self.rows: block row l = [A^(l+1) x0 + D_l, A^l B_0 .. B_l] (eq. (20) + D), one product per
        step. x0 (13,); disturbance (k, 13) or None."""
        k, n, nu = self.k, N_STATE, self.nu
        a_d, rows = self.a_d, self.rows
        self._b_diag[...] = self.b_d.transpose(0, 2, 1, 3).reshape(k, n, nu)
        rows[:n, 0] = a_d @ x0
        if disturbance is not None:
            rows[:n, 0] += disturbance[0]
        for step in range(1, k):
            width = 1 + step * nu
            rows[step * n:(step + 1) * n, :width] = a_d @ rows[(step - 1) * n:step * n, :width]
            if disturbance is not None:
                rows[step * n:(step + 1) * n, 0] += disturbance[step]

    def gradient(self, x_ref: FloatArray) -> FloatArray:
        """f (k n_u,) = 2 B_qp^T Q (free - y) of eq. (25) (scaled) for x_ref (k, 13), from self.rows."""
        rows = self.rows
        err = (rows[:, 0] - x_ref.reshape(-1)) * self.q_all
        f: FloatArray = 2.0 * (rows[:, 1:].T @ err)
        return f

    def hessian(self) -> None:
        """Fill self.h's lower triangle with the scaled H of eq. (24): block row l = 2 (W_l B_l)^T [A^l B_0
        .. B_l] (W_l = Q + A^T W_(l+1) A), plus 2 R S^2 on the diagonal."""
        k, n, nu = self.k, N_STATE, self.nu
        a_d, rows, w, h = self.a_d, self.rows, self.w, self.h
        w[k - 1] = np.diag(self.q)
        for step in range(k - 2, -1, -1):
            w[step] = a_d.T @ w[step + 1] @ a_d
            w[step].flat[::n + 1] += self.q
        g = w @ self._b_diag  # (k, 13, n_u)
        for step in range(k):
            h[step * nu:(step + 1) * nu, :(step + 1) * nu] = \
                g[step].T @ rows[step * n:(step + 1) * n, 1:1 + (step + 1) * nu]
        h *= 2.0
        self._h_diag_view += self.h_diag

    def stance_rows(self, stance: IntArray, foot_yaw: FloatArray, leg_jacobians: FloatArray | None
                    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The constraint rows of the stance foot-steps `stance` (indices into the 2k foot-steps): C_s
        (n_st, r, n_f) scaled, and lo, hi (n_st r,) with DAQP's infinity on free sides."""
        jac = None if leg_jacobians is None else leg_jacobians[self.foot_of[stance]]
        n_rows, lo_st, hi_st = self._stance_bounds[leg_jacobians is not None]
        c_s = self.foot_rows[stance]
        self.feet.fill(c_s, foot_yaw.reshape(-1)[stance], jac)
        c_s = c_s[:, :n_rows] * self.scale_f
        return c_s, np.tile(lo_st, stance.size), np.tile(hi_st, stance.size)

    def solve_ldp(self, stance: IntArray, f: FloatArray, c_s: FloatArray, lo: FloatArray, hi: FloatArray
                  ) -> tuple[FloatArray | None, float, str, int, float]:
        """The QP over the stance variables as an LDP with DAQP: (z (k n_u,) or None, cost, status,
        iterations, s wall from the factorisation to z)."""
        import daqp  # noqa: PLC0415 (only needed for solver "daqp")

        t1 = time.perf_counter()
        var = self.var_index[stance].reshape(-1)
        h_s = self.h[np.ix_(var, var)]
        try:
            chol = np.linalg.cholesky(h_s)
        except np.linalg.LinAlgError:
            return None, float("nan"), "not positive definite", 0, time.perf_counter() - t1
        l_inv, _ = dtrtri(chol, lower=1)
        l_inv_t = np.ascontiguousarray(l_inv.T)  # L^-T, upper triangular
        v = l_inv @ f[var]
        m = (c_s @ l_inv_t.reshape(stance.size, self.nf, -1)).reshape(-1, var.size)
        mv = m @ v
        u, _, flag, info = daqp.solve(None, None, m, hi + mv, lo + mv, np.zeros(m.shape[0], np.intc))
        status = DAQP_STATUS.get(int(flag), f"exitflag {int(flag)}")
        iters = int(info.get("iterations", -1))
        if int(flag) != 1:
            return None, float("nan"), status, iters, time.perf_counter() - t1
        u = np.asarray(u)
        z = np.zeros(self.k * self.nu)
        z[var] = l_inv_t @ (u - v)
        cost = float(0.5 * (u @ u - v @ v))  # = 1/2 z'Hz + f'z
        return z, cost, status, iters, time.perf_counter() - t1
