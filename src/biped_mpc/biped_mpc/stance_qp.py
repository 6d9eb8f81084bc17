"""The DAQP path of the MPC: the condensed QP over the stance feet's inputs only, built from the structure of
the model and handed to DAQP as a least-distance problem (LDP).

Same optimum as the condensed QP of qp_build.CondensedQp (eq. (20)-(25)), computed with less work:
- **Swing inputs eliminated.** A swing foot's inputs are fixed at 0 (eq. (16)), so its variables and rows
  leave the QP: n_s = n_f x (stance feet-steps) variables (50 of 100 while walking), only the stance rows.
- **B_qp in closed form.** A_c^3 = 0 and A_c^2 B_c = 0 (B_c acts on omega and v only, and nothing in A_c
  reads Theta or p), so A_d^m = I + m dt A_c + (m dt)^2/2 A_c^2 and block (i, j) of B_qp (eq. (20)) is
  dt B_c,j + (i - j + 1/2) dt^2 A_c B_c,j: in the omega and v rows dt B_w,j and dt B_v, in the Theta and p
  rows (i - j + 1/2) dt^2 R_z^T B_w,j and (i - j + 1/2) dt^2 B_v, with B_w,j = I_G^-1 ([r]x W_F + W_M)
  (3, n_f, the only part that changes: r_feet, foot yaws, yaw) and B_v = W_F / m (eq. (9), (10)).
- **H and f from it without forming B_qp.** With Q diagonal, block (j, l) of H = 2 (B_qp^T Q B_qp + R)
  (eq. (24)) is 2 [N_jl dt^2 (B_w,j^T Q_w B_w,l + B_v^T Q_v B_v) + S_jl (B_w,j^T R_z Q_Theta R_z^T B_w,l +
  B_v^T Q_p B_v)] + 2 R, N_jl = k - max(j, l), S_jl = dt^4 sum_(i >= max(j, l)) (i - j + 1/2)(i - l + 1/2):
  two products of the (3, k n_u) stacked B_w per tick, the rest set up once. f = 2 B_qp^T Q (free - y)
  (eq. (25)) from the reverse sums sigma_j = sum_(i>=j) e_i, tau_j = sum_(i>=j) (i - j + 1/2) e_i of the
  errors e_i; the free response x_(l+1) = A_d x_l + d_l is stepped (k products of 13 x 13).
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

from biped_mpc.dynamics import N_STATE, continuous_a, skew_stack, wrench_maps
from biped_mpc.qp_build import INF, FootConstraints, scale_stance_bounds
from biped_mpc.small_linalg import cholesky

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


@dataclass
class ContactPattern:
    """What depends only on a contact table (k, 2) (and on whether the torque rows exist), built once per
    table seen (a gait repeats a few): the stance foot-steps (n_st,) (indices into the 2k), their variables
    (n_s,) and feet (n_st,), a rows buffer (n_st, r, n_f) holding the constant rows, the bounds lo, hi
    (n_st r_used,) with DAQP's infinity, and the constant parts of H on the stance variables."""

    stance: IntArray
    var: IntArray
    foot: IntArray
    rows: FloatArray
    n_rows: int
    lo: FloatArray
    hi: FloatArray
    n_h: FloatArray
    s_h: FloatArray
    h_const: FloatArray


class StanceQp:
    """The condensed MPC QP of one horizon, model and weight set, over the stance inputs (module docstring).
    Buffers and fixed structure are set up once; `solve` fills in and solves one problem."""

    def __init__(self, horizon: int, dt: float, mass: float, inertia: FloatArray, q_diag: FloatArray,
                 r_diag: FloatArray, scale: FloatArray, feet: FootConstraints) -> None:
        self.k, self.dt, self.mass = horizon, dt, mass
        self.inv_inertia_b = np.linalg.inv(inertia)  # body frame
        self.spec, self.feet, self.nf = feet.spec, feet, feet.nf
        k, n, nf = horizon, N_STATE, feet.nf
        self.nu = nu = 2 * nf
        q = q_diag[:n]  # one step's state weights (the same every step)
        self.q_all = q_diag
        self.q_theta, self.q_p, self.q_w, self.q_v = (np.diag(q[i:i + 3]) for i in (0, 3, 6, 9))
        self.scale, self.scale_f = scale, scale[:nf]
        self.w_f = wrench_maps(self.spec, np.zeros(1))[0, :3]  # (3, n_f): the force part, yaw-free
        b_v = np.tile(self.w_f / mass * self.scale_f, (1, 2 * k))  # (3, k n_u) v rows of B_c, scaled
        # the step weights of H's two parts (module docstring): block (j, l) sums over i >= max(j, l)
        # N = k - max(j, l) terms of the omega/v part and S = sum (i - j + 1/2)(i - l + 1/2) dt^4 of the
        # Theta/p part
        j = np.arange(k)
        last = np.maximum.outer(j, j)
        n_w = np.zeros((k, k))
        s_w = np.zeros((k, k))
        for i in range(k):
            mask = i >= last
            n_w += mask
            s_w += mask * np.outer(i - j + 0.5, i - j + 0.5)
        ones = np.ones((nu, nu))
        self.n_h = np.asarray(2.0 * dt * dt * np.kron(n_w, ones), np.float64)  # (k n_u, k n_u)
        self.s_h = np.asarray(2.0 * dt**4 * np.kron(s_w, ones), np.float64)
        self.h_const = self.n_h * (b_v.T @ self.q_v @ b_v) + self.s_h * (b_v.T @ self.q_p @ b_v)
        self.h_const += np.diag(2.0 * r_diag * scale**2)  # 2 R S^2
        self.b_v = b_v
        self.b_w = np.zeros((3, k * nu))  # omega rows of every step's B_c, scaled: [B_w,0 .. B_w,k-1]
        # A_d = I + A_c dt + A_c^2 dt^2/2 (exact: A_c^3 = 0), constant but for its Theta-omega block
        a_c = continuous_a(0.0)
        self.a_d = np.eye(n) + a_c * dt + (a_c @ a_c) * (dt * dt / 2.0)
        self.free = np.zeros((k, n))
        self.steps = np.arange(k, dtype=float)[:, None]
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
        self._patterns: dict[tuple[bytes, bool], ContactPattern] = {}

    MAX_PATTERNS = 64  # contact tables kept (a walking gait has ~10); the cache is emptied when full

    def pattern(self, contact: BoolArray, has_jac: bool) -> ContactPattern:
        """The ContactPattern of the contact table (k, 2) bool, from the cache or built."""
        key = (np.asarray(contact, bool).tobytes(), has_jac)
        pat = self._patterns.get(key)
        if pat is None:
            if len(self._patterns) >= self.MAX_PATTERNS:
                self._patterns.clear()
            stance = np.flatnonzero(np.asarray(contact, bool).reshape(-1))
            var = self.var_index[stance].reshape(-1)
            n_rows, lo_st, hi_st = self._stance_bounds[has_jac]
            sel = np.ix_(var, var)
            pat = ContactPattern(stance, var, self.foot_of[stance], self.foot_rows[stance].copy(), n_rows,
                                 np.tile(lo_st, stance.size), np.tile(hi_st, stance.size), self.n_h[sel],
                                 self.s_h[sel], self.h_const[sel])
            self._patterns[key] = pat
        return pat

    def solve(self, x0: FloatArray, x_ref: FloatArray, contact: BoolArray, r_feet: FloatArray,
              foot_yaw: FloatArray, leg_jacobians: FloatArray | None, yaw_avg: float,
              disturbance: FloatArray | None, fraction: FloatArray | None = None) -> StanceSolution:
        """Build and solve one MPC problem (MpcProblem's fields; fraction its contact_fraction) with DAQP."""
        w_maps, rz = self.dynamics(yaw_avg, r_feet, foot_yaw)
        free = self.free_response(x0, disturbance)
        f = self.gradient(free, x_ref, rz)
        pat = self.pattern(contact, leg_jacobians is not None)
        if pat.stance.size == 0:  # no foot on the ground over the horizon: nothing to choose
            return StanceSolution(np.zeros(self.k * self.nu), 0.0, "optimal", 0, 0.0, w_maps)
        h_s = self.hessian(rz, pat)
        c_s = self.stance_rows(pat, foot_yaw, leg_jacobians, w_maps)
        lo, hi = pat.lo, pat.hi
        if fraction is not None:  # step-average inputs of feet on the ground for part of a step
            share = np.asarray(fraction, float).reshape(-1)[pat.stance]
            lo_s, hi_s = scale_stance_bounds(lo.reshape(share.size, -1), hi.reshape(share.size, -1), share,
                                             DAQP_INF)
            lo, hi = lo_s.reshape(-1), hi_s.reshape(-1)
        z, cost, status, iters, solve_s = self.solve_ldp(pat, h_s, f, c_s, lo, hi)
        return StanceSolution(z, cost, status, iters, solve_s, w_maps)

    def dynamics(self, yaw_avg: float, r_feet: FloatArray, foot_yaw: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
        """Fill self.b_w (3, k n_u), the omega rows of B_c of every step (scaled columns): I_G^-1 ([r]x W_F +
        W_M) (eq. (9), (10)) for r_feet (k, 2, 3) m and foot_yaw (k, 2) rad, and self.a_d, A_d of yaw_avg
        rad (eq. (12)); returns the wrench maps (k, 2, 6, n_f) and R_z(yaw_avg) (3, 3)."""
        c, s = np.cos(yaw_avg), np.sin(yaw_avg)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        inv_i = rz @ self.inv_inertia_b @ rz.T  # I_G^-1 (eq. (10))
        self.a_d[0:3, 6:9] = rz.T * self.dt
        w = wrench_maps(self.spec, foot_yaw)  # (k, 2, 6, n_f)
        b_w = inv_i @ (skew_stack(r_feet) @ self.w_f + w[..., 3:, :])  # (k, 2, 3, n_f)
        self.b_w.reshape(3, self.k, 2, self.nf)[...] = (b_w * self.scale_f).transpose(2, 0, 1, 3)
        return w, rz

    def free_response(self, x0: FloatArray, disturbance: FloatArray | None) -> FloatArray:
        """(k, 13) the prediction without inputs, x_(l+1) = A_d x_l + d_l from x0 (eq. (20) + D). x0 (13,);
        disturbance (k, 13) or None."""
        a_d, out = self.a_d, self.free
        x = x0
        for step in range(self.k):
            x = a_d @ x
            if disturbance is not None:
                x = x + disturbance[step]
            out[step] = x
        return out

    def gradient(self, free: FloatArray, x_ref: FloatArray, rz: FloatArray) -> FloatArray:
        """f (k n_u,) = 2 B_qp^T Q (free - y) of eq. (25), scaled, for the free response and x_ref (k, 13):
        block (i, j) of B_qp is dt B_c,j + (i - j + 1/2) dt^2 A_c B_c,j, so f_j = 2 (B_w,j^T g_w,j + B_v^T
        g_v,j) with the reverse sums sigma_j = sum_(i>=j) e_i and tau_j = sum_(i>=j) (i - j + 1/2) e_i."""
        k, dt = self.k, self.dt
        err = free - x_ref
        sigma = np.cumsum(err[::-1], axis=0)[::-1]
        tau = np.cumsum((err * (self.steps + 0.5))[::-1], axis=0)[::-1] - self.steps * sigma
        g_w = dt * (sigma[:, 6:9] @ self.q_w) + (dt * dt) * (tau[:, 0:3] @ (self.q_theta @ rz.T))
        g_v = dt * (sigma[:, 9:12] @ self.q_v) + (dt * dt) * (tau[:, 3:6] @ self.q_p)
        nu = self.nu
        f = (g_w[:, None, :] @ self.b_w.reshape(3, k, nu).transpose(1, 0, 2)
             + g_v[:, None, :] @ self.b_v.reshape(3, k, nu).transpose(1, 0, 2))
        out: FloatArray = 2.0 * f.reshape(-1)
        return out

    def hessian(self, rz: FloatArray, pat: ContactPattern) -> FloatArray:
        """The scaled H (n_s, n_s) of eq. (24) on the stance variables of `pat`: block (j, l) = 2 [N_jl dt^2
        (B_w^T Q_w B_w + B_v^T Q_v B_v) + S_jl (B_w^T R_z Q_Theta R_z^T B_w + B_v^T Q_p B_v)] + 2 R S^2
        (the constant parts set up once). rz (3, 3) R_z(yaw_avg)."""
        b_w = self.b_w[:, pat.var]
        q_t = rz @ self.q_theta @ rz.T
        h: FloatArray = pat.n_h * (b_w.T @ (self.q_w @ b_w)) + pat.s_h * (b_w.T @ (q_t @ b_w)) + pat.h_const
        return h

    def stance_rows(self, pat: ContactPattern, foot_yaw: FloatArray, leg_jacobians: FloatArray | None,
                    w_maps: FloatArray) -> FloatArray:
        """The scaled constraint rows C_s (n_st, r_used, n_f) of the stance foot-steps of `pat` for foot_yaw
        (k, 2) rad, leg_jacobians (2, 6, 5) or None and the wrench maps (k, 2, 6, n_f)."""
        jac = None if leg_jacobians is None else leg_jacobians[pat.foot]
        self.feet.fill(pat.rows, foot_yaw.reshape(-1)[pat.stance], jac,
                       w_maps.reshape(-1, 6, self.nf)[pat.stance])
        c_s: FloatArray = pat.rows[:, :pat.n_rows] * self.scale_f
        return c_s

    def solve_ldp(self, pat: ContactPattern, h_s: FloatArray, f: FloatArray, c_s: FloatArray,
                  lo: FloatArray | None = None, hi: FloatArray | None = None
                  ) -> tuple[FloatArray | None, float, str, int, float]:
        """The QP over the stance variables (H h_s (n_s, n_s), f (k n_u,), rows c_s with bounds lo, hi, by
        default pat's) as an LDP with DAQP: (z (k n_u,) or None, cost, status, iterations, s wall from the
        factorisation to z)."""
        import daqp  # noqa: PLC0415 (only needed for solver "daqp")

        t1 = time.perf_counter()
        var = pat.var
        try:
            chol = cholesky(h_s)
        except np.linalg.LinAlgError:
            return None, float("nan"), "not positive definite", 0, time.perf_counter() - t1
        l_inv, _ = dtrtri(chol, lower=1)  # Fortran order: its transpose L^-T is C-contiguous
        l_inv_t = l_inv.T
        v = l_inv @ f[var]
        m = (c_s @ l_inv_t.reshape(pat.stance.size, self.nf, -1)).reshape(-1, var.size)
        mv = m @ v
        lo = pat.lo if lo is None else lo
        hi = pat.hi if hi is None else hi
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
