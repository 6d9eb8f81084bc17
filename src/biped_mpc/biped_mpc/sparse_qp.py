"""The MPC QP in the form OSQP is made for: sparse, the states kept as decision variables (not condensed).

Variables v = [x_1 .. x_k (13 each), z_0 .. z_(k-1) (n_u each)], z = U / scale as in the condensed QP:
    min_v  sum_i (x_i - y_i)^T Q (x_i - y_i) + U^T K U       (eq. (13); = 1/2 v^T P v + q^T v + const,
                                                               P = 2 diag(Q.., K S^2), q = [-2 Q y; 0])
    s.t.   x_(i+1) - A_d x_i - B_i S z_i = d_i  (x_0 given: the right side of step 0 is A_d x_0 + d_0)
           the foot rows C_i S z_i in [lo, hi] of the condensed QP (qp_build.FootConstraints)
so its optimum is the condensed QP's (same cost up to a constant, same constraints). P is constant; A's
sparsity pattern is fixed (the structural nonzeros of A_d, B_i and the foot rows): OSQP is set up once,
then each tick updates q, l, u and A's values (KKT refactorisation) and warm-starts from the previous
solution shifted by one step (the horizon advances by one MPC period between ticks).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp
from biped_core.arrays import BoolArray, FloatArray, IntArray

from biped_mpc.dynamics import N_STATE, continuous_a, discrete_steps, skew_stack, wrench_maps
from biped_mpc.qp_build import INF, FootConstraints


@dataclass
class SparseSolution:
    """One OSQP solve of the sparse QP: z (k n_u,) scaled inputs and states (k, 13), or None if not solved."""

    z: FloatArray | None
    states: FloatArray | None
    cost: float
    status: str
    iterations: int
    solve_s: float  # s wall, OSQP update() + solve()


class SparseMpcQp:
    """The non-condensed MPC QP with OSQP (module docstring), for one horizon, model and weight set."""

    def __init__(self, horizon: int, dt: float, mass: float, inertia: FloatArray, q_diag: FloatArray,
                 r_diag: FloatArray, scale: FloatArray, feet: FootConstraints, settings: dict[str, object]
                 ) -> None:
        self.k, self.dt, self.mass, self.inertia = horizon, dt, mass, inertia
        self.spec, self.feet, self.nf = feet.spec, feet, feet.nf
        k, n, nu = horizon, N_STATE, 2 * feet.nf
        self.nu = nu
        self.n_x, self.n_z = n * k, nu * k
        self.n_eq, self.n_con = n * k, 2 * k * feet.rows
        self.q_diag, self.scale = q_diag, scale
        self.scale_u = scale[:nu]
        self.rows = np.tile(feet.template, (2 * k, 1, 1))  # (2k, r, n_f) unscaled foot rows
        self._src, pattern = self._structure()
        p_diag = np.concatenate([2.0 * q_diag, 2.0 * r_diag * scale**2])
        keep = p_diag != 0.0
        idx = np.flatnonzero(keep)
        p = sp.csc_matrix((p_diag[keep], (idx, idx)), shape=(self.n_x + self.n_z,) * 2)
        self._solver = osqp.OSQP()
        m = self.n_eq + self.n_con
        self._solver.setup(p, np.zeros(self.n_x + self.n_z), pattern, -np.ones(m), np.ones(m), verbose=False,
                           **settings)
        self._x_prev: FloatArray | None = None
        self._y_prev: FloatArray | None = None
        # the candidate values of A, in the order _src refers to: [1, -A_d (169), -B_d S (k 13 n_u), the
        # scaled foot rows (2k r n_f)]; the constant ones are set here, the rest per tick through the views
        off_b = 1 + n * n
        off_c = off_b + k * n * nu
        self._vals = np.zeros(off_c + 2 * k * feet.rows * self.nf)
        self._vals[0] = 1.0
        self._vals_a = self._vals[1:off_b]
        self._vals_b = self._vals[off_b:off_c].reshape(k, n, 2, self.nf)
        self._vals_c = self._vals[off_c:].reshape(2 * k, feet.rows, self.nf)
        a_c = continuous_a(0.0)
        self._a_d = np.eye(n) + a_c * dt + (a_c @ a_c) * (dt * dt / 2.0)  # R_z^T dt filled per tick
        self._vals_a[:] = -self._a_d.reshape(-1)
        self._inv_inertia_b = np.linalg.inv(inertia)
        self._w_f = wrench_maps(self.spec, np.zeros(1))[0, :3]  # (3, n_f) the force part of W_f
        b_v = (-self._w_f / mass * self.scale[:self.nf])[:, None, :]  # -B_v S (3, 1, n_f): v rows of B_c
        self._vals_b[:, 3:6] = b_v * (dt * dt / 2.0)
        self._vals_b[:, 9:12] = b_v * dt
        self._ax = np.empty(self._src.size)
        self._lo, self._hi = np.zeros(m), np.zeros(m)
        self._bounds_key: tuple[bytes, bool] | None = None
        self._q = np.zeros(self.n_x + self.n_z)
        self._q_x = -2.0 * q_diag
        self._foot_of = np.tile([0, 1], k)

    # --- structure: the sparsity pattern of A and where each of its values comes from ----------------------
    def _structure(self) -> tuple[IntArray, sp.csc_matrix]:
        """(src, A): src (nnz,) the index into the values buffer of each of A's CSC values; A (n_eq + m, n)
        the matrix with that pattern (values from random data, every structural entry nonzero)."""
        k, n, nu, nf, r = self.k, N_STATE, self.nu, self.nf, self.feet.rows
        rng = np.random.default_rng(1)
        masks_a, masks_b, masks_c = [], [], []
        for _ in range(3):  # structural nonzeros: the union over random problems
            a_d, b_d = discrete_steps(self.spec, self.mass, self.inertia, rng.uniform(-3, 3),
                                      rng.normal(scale=0.3, size=(k, 2, 3)), rng.uniform(-3, 3, (k, 2)),
                                      self.dt)
            rows = self.rows.copy()
            self.feet.fill(rows, rng.uniform(-3, 3, 2 * k), rng.normal(size=(2 * k, 6, 5)))
            masks_a.append(a_d != 0.0)
            masks_b.append(b_d != 0.0)
            masks_c.append(rows != 0.0)
        mask_a, mask_b, mask_c = (np.logical_or.reduce(ms) for ms in (masks_a, masks_b, masks_c))
        off_a, off_b = 1, 1 + n * n
        off_c = off_b + k * n * nu
        ri, ci, src = [], [], []
        eye = np.arange(n)
        for i in range(k):  # + x_(i+1)
            ri.append(i * n + eye)
            ci.append(i * n + eye)
            src.append(np.zeros(n, np.int64))
        ar, ac = np.nonzero(mask_a)
        for i in range(1, k):  # - A_d x_i in the row block of step i (x_i is variable block i - 1)
            ri.append(i * n + ar)
            ci.append((i - 1) * n + ac)
            src.append(off_a + ar * n + ac)
        bs, br, bc = np.nonzero(mask_b)  # - B_i S z_i
        ri.append(bs * n + br)
        ci.append(self.n_x + bs * nu + bc)
        src.append(off_b + (bs * n + br) * nu + bc)
        cb, cr, cc = np.nonzero(mask_c)  # the foot rows, block diagonal on z
        ri.append(self.n_eq + cb * r + cr)
        ci.append(self.n_x + cb * nf + cc)
        src.append(off_c + (cb * r + cr) * nf + cc)
        rows_i, cols_i, src_i = (np.concatenate(v) for v in (ri, ci, src))
        order = np.lexsort((rows_i, cols_i))
        rows_i, cols_i, src_i = rows_i[order], cols_i[order], src_i[order]
        indptr = np.searchsorted(cols_i, np.arange(self.n_x + self.n_z + 1))
        data = rng.uniform(0.5, 1.5, rows_i.size)
        a = sp.csc_matrix((data, rows_i, indptr), shape=(self.n_eq + self.n_con, self.n_x + self.n_z))
        return src_i, a

    # --- per tick ----------------------------------------------------------------------------------------
    def solve(self, x0: FloatArray, x_ref: FloatArray, contact: BoolArray, r_feet: FloatArray,
              foot_yaw: FloatArray, leg_jacobians: FloatArray | None, yaw_avg: float,
              disturbance: FloatArray | None, fraction: FloatArray | None = None) -> SparseSolution:
        """Update the QP with one MPC problem (MpcProblem's fields; fraction its contact_fraction) and solve
        it warm-started."""
        k, n = self.k, N_STATE
        w_maps = self._dynamics(yaw_avg, r_feet, foot_yaw)  # A_d, B_d S into the values buffer
        jac = None if leg_jacobians is None else leg_jacobians[self._foot_of]
        self.feet.fill(self.rows, foot_yaw.reshape(-1), jac, w_maps.reshape(-1, 6, self.nf))
        np.multiply(self.rows, self.scale[:self.nf], out=self._vals_c)
        np.take(self._vals, self._src, out=self._ax)
        lo, hi = self._lo, self._hi
        share = None if fraction is None else np.asarray(fraction, float).reshape(-1)
        key = (np.asarray(contact, bool).tobytes() + (b"" if share is None else share.tobytes()),
               leg_jacobians is not None)
        if key != self._bounds_key:  # the foot rows' bounds change with the contact table only
            lo_c, hi_c = self.feet.bounds(np.asarray(contact, bool).reshape(-1), leg_jacobians is not None,
                                          share)
            lo[self.n_eq:] = np.where(lo_c > -INF / 2, lo_c, -np.inf)
            hi[self.n_eq:] = np.where(hi_c < INF / 2, hi_c, np.inf)
            self._bounds_key = key
        rhs = lo[:self.n_eq].reshape(k, n)
        if disturbance is None:
            rhs[:] = 0.0
        else:
            rhs[:] = disturbance
        rhs[0] += self._a_d @ x0
        hi[:self.n_eq] = lo[:self.n_eq]
        np.multiply(self._q_x, x_ref.reshape(-1), out=self._q[:self.n_x])
        t1 = time.perf_counter()
        self._solver.update(q=self._q, l=lo, u=hi, Ax=self._ax)
        if self._x_prev is not None and self._y_prev is not None:
            self._solver.warm_start(x=self._x_prev, y=self._y_prev)
        res = self._solver.solve(raise_error=False)
        solve_s = time.perf_counter() - t1
        ok = res.info.status_val == 1 and res.x is not None
        if not ok:
            self._x_prev = self._y_prev = None
            return SparseSolution(None, None, float("nan"), str(res.info.status), int(res.info.iter), solve_s)
        self._x_prev, self._y_prev = self._shifted(res.x, res.y)
        states = res.x[:self.n_x].reshape(k, n)
        return SparseSolution(res.x[self.n_x:].copy(), states.copy(), float(res.info.obj_val),
                              str(res.info.status), int(res.info.iter), solve_s)

    def _dynamics(self, yaw_avg: float, r_feet: FloatArray, foot_yaw: FloatArray) -> FloatArray:
        """Write -A_d (yaw_avg rad) and -B_d S of every step (r_feet (k, 2, 3) m, foot_yaw (k, 2) rad) into
        the values buffer, by the model's structure (as stance_qp: A_c^2 B_c = 0, so B_d = B_c dt + A_c B_c
        dt^2/2, and only the omega rows I_G^-1 ([r]x W_F + W_M) change); returns the wrench maps (k, 2, 6,
        n_f). The same A_d, B_d as dynamics.discrete_steps up to round-off (test_stance_qp)."""
        c, s = np.cos(yaw_avg), np.sin(yaw_avg)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        inv_i = rz @ self._inv_inertia_b @ rz.T
        dt = self.dt
        self._a_d[0:3, 6:9] = rz.T * dt
        self._vals_a.reshape(N_STATE, N_STATE)[0:3, 6:9] = -self._a_d[0:3, 6:9]
        w = wrench_maps(self.spec, foot_yaw)
        b_w = inv_i @ (skew_stack(r_feet) @ self._w_f + w[..., 3:, :])  # (k, 2, 3, n_f)
        b_w *= -self.scale[:self.nf]  # -B S
        b = self._vals_b  # (k, 13, 2, n_f) view
        b[:, 6:9] = (b_w * dt).transpose(0, 2, 1, 3)
        b[:, 0:3] = ((rz.T * (dt * dt / 2.0)) @ b_w).transpose(0, 2, 1, 3)
        return w

    def _shifted(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The solution advanced by one step (the next tick's horizon starts one MPC period later), the last
        step repeated: primal x (n,) and dual y (n_eq + m,)."""
        k, n, nu, rr = self.k, N_STATE, self.nu, 2 * self.feet.rows

        def shift(v: FloatArray, width: int) -> FloatArray:
            b = v.reshape(k, width)
            return np.concatenate([b[1:], b[-1:]]).reshape(-1)

        xs = np.concatenate([shift(x[:self.n_x], n), shift(x[self.n_x:], nu)])
        ys = np.concatenate([shift(y[:self.n_eq], n), shift(y[self.n_eq:], rr)])
        return xs, ys
