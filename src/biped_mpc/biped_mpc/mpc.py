"""Condensed convex MPC on the simplified dynamics (Li & Nguyen, Section III-B/C, eq. (12)-(25)).

Over a horizon of k steps of dt (default 10 x 30 ms), the cost of eq. (13) under the dynamics of eq. (14),
condensed with X = A_qp x0 + B_qp U (eq. (20)), is the QP (eq. (21), (24), (25); M = Q tiled, K = R)
    min_U 1/2 U^T H U + U^T f,   H = 2 (B_qp^T M B_qp + K),  f = 2 B_qp^T M (A_qp x0 - y)
subject to, for each step and each stance foot, in the foot's yaw frame:
    |F_x|, |F_y| <= mu F_z            friction pyramid                                   (eq. (17))
    F_min <= F_z <= F_max                                                                (eq. (18))
    -l_toe F_z <= M_y <= l_heel F_z   centre of pressure on the line foot                (not in the paper)
    |M_z| <= mu l_foot/2 F_z          yaw moment within torsional friction               (not in the paper)
    |tau| = |-J^T W u| <= tau_max     joint torques through the linearised map           (eq. (19), (26))
and u = 0 for a swing foot (the equality of eq. (16) and (23), written as bounds l = u = 0). Model 1 applies
the friction and F_z bounds at each of its toe/heel points; model 2 bounds M_x like M_y.

DAQP solves it by default (MpcConfig.solver "daqp"): the scaled dense QP with DAQP (dual active-set, exact
up to round-off; rows with lower == upper as equalities, rows free on both sides dropped), cold each call —
on this QP several times faster than OSQP, and exact (README Benchmarks, `biped bench mpc`).
MpcConfig.solver "osqp" sets the problem structure up once, then updates values and warm-starts each call
(ADMM: its answer is within eps of the optimum, its iteration count has a long tail on this ill-conditioned
QP).
Decision variables are scaled (forces in 100 N, moments in 10 N m) for conditioning.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import osqp
import scipy.sparse as sp
from biped_core.arrays import BoolArray, FloatArray
from biped_core.config import mpc_dt_param, param
from biped_sim.robot_model import robot_constants

from biped_mpc.dynamics import (
    MODELS,
    N_STATE,
    ModelSpec,
    continuous_a,
    continuous_b,
    discretize,
    rot_z,
    wrench_map,
)

INF = 1e20
SOLVERS = ("osqp", "daqp")
_ROBOT = robot_constants()
DAQP_INF = 1e30  # DAQP's own infinity
# DAQP exit flags (daqp/include/constants.h)
DAQP_STATUS = {2: "soft_optimal", 1: "optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
               -4: "iteration_limit", -5: "nonconvex", -6: "overdetermined_initial"}


@dataclass(frozen=True)
class MpcConfig:
    """MPC parameters (defaults: the paper's Section IV, plus the authors' later code where the paper is
    silent)."""

    horizon: int = param(10, "steps", "MPC horizon")
    dt: float = mpc_dt_param()
    model: int = param(3, "", "simplified dynamics model (Section III-A): 1 toe and heel forces, 2 force and "
                       "3-D moment, 3 force and the moments about the foot's y and z", choices=MODELS)
    # the single rigid body: the whole robot's mass, the trunk's inertia (paper Table I), from the MJCF
    mass: float = _ROBOT.mass  # kg
    inertia: tuple[float, float, float] = _ROBOT.trunk_inertia  # kg m^2, body-frame diagonal
    mu: float = param(0.5, "", "friction coefficient of the pyramid (the authors' later code)")
    fz_min: float = param(1.0, "N", "least normal force of a stance foot")
    fz_max: float = param(250.0, "N", "largest normal force of a stance foot")
    torque_limit: float = _ROBOT.torque_limit  # N m, |J^T u| bound of eq. (19), the actuators' limit
    torque_constraint: bool = param(True, "", "apply the joint torque bound |J^T u| <= tau_max in the QP")
    l_toe: float = _ROBOT.l_toe  # m, toe ahead of the foot point (MJCF)
    l_heel: float = _ROBOT.l_heel  # m, heel behind the foot point (MJCF)
    q_weights: tuple[float, ...] = param(
        (100.0, 100.0, 20.0, 50.0, 50.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0), "",
        "state weights: roll pitch yaw, x y z, wx wy wz, vx vy vz (paper Section IV)")
    r_weight: float = param(1e-5, "1/N^2", "input weight, per N^2 and (N m)^2")
    eps_abs: float = param(1e-5, "", "OSQP absolute tolerance")
    eps_rel: float = param(1e-5, "", "OSQP relative tolerance")
    max_iter: int = param(4000, "", "OSQP iteration limit")
    solver: str = param("daqp", "", "QP solver: daqp (exact dual active set, cold) or osqp (warm-started "
                        "ADMM, set up once)", choices=SOLVERS, name="qp_solver")
    polishing: bool = param(False, "", "OSQP solution polishing")

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: {self.solver!r} is not one of {'|'.join(SOLVERS)}")
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {self.horizon}")
        if self.dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {self.dt}")
        if self.model not in MODELS:
            raise ValueError(f"model: {self.model!r} is not one of 1|2|3")
        if not 0 < self.mu <= 2:
            raise ValueError(f"mu must be in (0, 2], got {self.mu}")
        if not 0 <= self.fz_min < self.fz_max:
            raise ValueError(f"need 0 <= fz_min < fz_max, got {self.fz_min}, {self.fz_max}")
        if len(self.q_weights) != 12 or min(self.q_weights) < 0:
            raise ValueError("q_weights needs 12 non-negative values")

    @property
    def spec(self) -> ModelSpec:
        return ModelSpec(self.model, self.l_toe, self.l_heel)


@dataclass
class MpcProblem:
    """Everything one MPC update needs, all in the world frame.

    x0 (13,) current state; x_ref (k, 13) reference for steps 1..k; contact (k, 2) bool stance table;
    r_feet (k, 2, 3) m, foot point minus CoM per step (step 0 from the current state, later ones from the
    reference: the exception of eq. (12)); foot_yaw (k, 2) rad; leg_jacobians (2, 6, 5) current foot Jacobians
    for the torque constraint (None: no torque rows); yaw_avg rad, average reference yaw for A; disturbance
    (k, 13) or None, a known state increment per step the model's inputs do not cause (the planner's swing-
    leg momentum, biped_mpc.leg_momentum), added to the prediction: X = A_qp x0 + B_qp U + D_qp (eq. (20)
    + D).
    """

    x0: FloatArray
    x_ref: FloatArray
    contact: BoolArray
    r_feet: FloatArray
    foot_yaw: FloatArray
    leg_jacobians: FloatArray | None
    yaw_avg: float
    disturbance: FloatArray | None = None  # (k, 13) known increments d_i: x_{i+1} = A x_i + B_i u_i + d_i


@dataclass
class MpcResult:
    """Outcome of one solve. `success` must be checked: on failure `wrenches` hold the fallback.

    Timings (wall, time.perf_counter):
    solve_time_ms  the QP solver's calls only: OSQP update() (new values, KKT refactorisation) + solve()
                   (setup() + solve() on the first call); DAQP daqp.solve() (its set-up/factorisation
                   included). Not included: building H, f, C and copying them into the solver's layout.
    update_time_ms the whole ConvexMpc.solve: QP build + solve_time_ms + unpacking (and the fallback).
    iterations is the solver's own count (OSQP ADMM iterations, DAQP active-set iterations).
    """

    success: bool
    status: str
    iterations: int
    solve_time_ms: float  # QP solver calls only (wall): OSQP update() + solve() / daqp.solve()
    update_time_ms: float  # whole ConvexMpc.solve: build + solve (wall)
    cost: float
    inputs: FloatArray  # (k, 2 n_f) raw inputs of the whole horizon
    wrenches: FloatArray  # (2, 6) [F; M] world frame at each foot point, first step
    predicted: FloatArray = field(default_factory=lambda: np.zeros((0, N_STATE)))  # (k, 13)


class ConvexMpc:
    """The condensed QP of eq. (20)-(25), built once and updated each call."""

    def __init__(self, cfg: MpcConfig) -> None:
        self.cfg = cfg
        self.spec = cfg.spec
        self.nf = self.spec.inputs_per_foot
        self.nu = 2 * self.nf
        self.n_var = cfg.horizon * self.nu
        self.inertia = np.diag(cfg.inertia)
        q = np.zeros(N_STATE)
        q[:12] = cfg.q_weights
        self.q_diag = np.tile(q, cfg.horizon)
        self.r_diag = np.full(self.n_var, cfg.r_weight)
        scale_f = np.full(self.nf, 100.0)
        if cfg.model != 1:
            scale_f[3:] = 10.0
        self.scale = np.tile(scale_f, 2 * cfg.horizon)  # U = scale * z
        self._rows_per_foot = self._foot_rows(0.0, np.ones((6, 5)), True)[0].shape[0]
        self.n_con = cfg.horizon * 2 * self._rows_per_foot
        self._p_mask = np.triu(np.ones((self.n_var, self.n_var), dtype=bool))
        self._a_mask = self._constraint_mask()
        self._solver: osqp.OSQP | None = None
        self._last_inputs: FloatArray | None = None

    # --- constraints -------------------------------------------------------------------------------------
    def _foot_rows(self, yaw: float, jac: FloatArray | None, stance: bool
                   ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Constraint rows (n_rows, n_f) on one foot's inputs and their bounds (n_rows,) each: friction
        (eq. (17)), F_z (eq. (18)), centre of pressure and torsion, joint torques (eq. (19)) and, for a swing
        foot, u = 0 (eq. (16)). yaw rad, the foot's; jac (6, 5) or None (no torque bound)."""
        cfg, nf = self.cfg, self.nf
        rz_t = rot_z(yaw).T
        rows, lo, hi = [], [], []

        def add(row: FloatArray, low: float, high: float) -> None:
            rows.append(row)
            lo.append(low if stance else -INF)
            hi.append(high if stance else INF)

        def force_rows(sel: slice, fz_low: float) -> None:
            e = np.zeros((3, nf))
            e[:, sel] = rz_t  # force in the foot yaw frame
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
            add(my + cfg.l_toe * fz, 0.0, INF)  # CoP not ahead of the toe
            add(my - cfg.l_heel * fz, -INF, 0.0)  # CoP not behind the heel
            mu_t = cfg.mu * (cfg.l_toe + cfg.l_heel) / 2.0
            add(mz - mu_t * fz, -INF, 0.0)
            add(mz + mu_t * fz, 0.0, INF)
            if cfg.model == 2:
                mx = m_local[0]
                add(mx - cfg.l_heel * fz, -INF, 0.0)
                add(mx + cfg.l_heel * fz, 0.0, INF)
        if cfg.torque_constraint:
            w = wrench_map(self.spec, yaw)
            tau_map = -(jac.T @ w) if jac is not None else np.zeros((5, nf))  # tau = -J^T W u (eq. (26))
            lim = cfg.torque_limit if jac is not None else INF
            for r in tau_map:
                add(r, -lim, lim)
        for i in range(nf):  # eq. (16): a swing foot exerts nothing
            e = np.zeros(nf)
            e[i] = 1.0
            rows.append(e)
            lo.append(-INF if stance else 0.0)
            hi.append(INF if stance else 0.0)
        return np.array(rows), np.array(lo), np.array(hi)

    def _constraint_mask(self) -> BoolArray:
        rng = np.random.default_rng(0)
        a, _, _ = self._constraint_matrix(np.full((self.cfg.horizon, 2), 0.3),
                                          rng.normal(size=(2, 6, 5)), np.ones((self.cfg.horizon, 2), bool))
        mask: BoolArray = a != 0.0
        return mask

    def _constraint_matrix(self, foot_yaw: FloatArray, jacs: FloatArray | None, contact: BoolArray
                           ) -> tuple[FloatArray, FloatArray, FloatArray]:
        k, nf, rpf = self.cfg.horizon, self.nf, self._rows_per_foot
        a = np.zeros((self.n_con, self.n_var))
        lo = np.empty(self.n_con)
        hi = np.empty(self.n_con)
        for step in range(k):
            for foot in range(2):
                jac = None if jacs is None else jacs[foot]
                rows, l_, h_ = self._foot_rows(foot_yaw[step, foot], jac, bool(contact[step, foot]))
                r0 = (step * 2 + foot) * rpf
                c0 = step * self.nu + foot * nf
                a[r0:r0 + rpf, c0:c0 + nf] = rows
                lo[r0:r0 + rpf] = l_
                hi[r0:r0 + rpf] = h_
        return a, lo, hi

    # --- condensing --------------------------------------------------------------------------------------
    def condense(self, prob: MpcProblem) -> tuple[FloatArray, FloatArray]:
        """A_qp (13k, 13) and B_qp (13k, k n_u) of eq. (20): A_d from the average reference yaw, B_d of each
        step from that step's foot positions (eq. (12)), discretised over cfg.dt s."""
        cfg = self.cfg
        k, n = cfg.horizon, N_STATE
        a_c = continuous_a(prob.yaw_avg)
        a_qp = np.zeros((n * k, n))
        b_qp = np.zeros((n * k, self.n_var))
        b_steps = []
        for step in range(k):
            b_c = continuous_b(self.spec, cfg.mass, self.inertia, prob.yaw_avg, prob.r_feet[step],
                               prob.foot_yaw[step])
            a_d, b_d = discretize(a_c, b_c, cfg.dt)
            b_steps.append(b_d)
        power = np.eye(n)
        for step in range(k):
            power = a_d @ power
            a_qp[step * n:(step + 1) * n] = power
        # block (i, j) = A^(i-j) B_j for j <= i
        for j in range(k):
            block = b_steps[j]
            for i in range(j, k):
                b_qp[i * n:(i + 1) * n, j * self.nu:(j + 1) * self.nu] = block
                block = a_d @ block
        return a_qp, b_qp

    def qp_matrices(self, prob: MpcProblem
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Scaled QP data of eq. (21)-(25): H (n, n), f (n,), C (m, n), lower (m,), upper (m,) in the variable
        z = U / scale (n = k n_u inputs, m constraint rows)."""
        a_qp, b_qp = self.condense(prob)
        y = prob.x_ref.reshape(-1)
        bq = b_qp * self.q_diag[:, None]
        h = 2.0 * (b_qp.T @ bq + np.diag(self.r_diag))  # eq. (24)
        free = a_qp @ prob.x0  # the prediction without inputs (eq. (20)) ...
        if prob.disturbance is not None:  # ... plus the known increments, D_i = A D_(i-1) + d_i
            a_d = a_qp[:N_STATE]  # A_qp's first block is A itself
            d_acc = np.zeros(N_STATE)
            for step, d in enumerate(np.asarray(prob.disturbance, float)):
                d_acc = a_d @ d_acc + d
                free[step * N_STATE:(step + 1) * N_STATE] += d_acc
        f = 2.0 * bq.T @ (free - y)  # eq. (25)
        c, lo, hi = self._constraint_matrix(prob.foot_yaw, prob.leg_jacobians, prob.contact)
        s = self.scale
        return h * np.outer(s, s), f * s, c * s[None, :], lo, hi

    # --- solve -------------------------------------------------------------------------------------------
    def solve(self, prob: MpcProblem) -> MpcResult:
        """Build and solve one MPC update. Never returns non-finite wrenches."""
        t0 = time.perf_counter()
        h, f, c, lo, hi = self.qp_matrices(prob)
        if self.cfg.solver == "daqp":
            x, cost, status, iters, qp_s = self._solve_daqp(h, f, c, lo, hi)
        else:
            x, cost, status, iters, qp_s = self._solve_osqp(h, f, c, lo, hi)
        ok = x is not None and bool(np.all(np.isfinite(x)))
        k = self.cfg.horizon
        if ok:
            inputs = (x * self.scale).reshape(k, self.nu)
            # eq. (16) exactly: OSQP meets the l = u = 0 bounds of a swing foot only to eps_prim (~1e-6 N)
            inputs[~np.repeat(prob.contact.astype(bool), self.nf, axis=1)] = 0.0
            self._last_inputs = inputs
        else:
            inputs = self._fallback_inputs(prob)
        wrenches = self.first_step_wrenches(inputs[0], prob.foot_yaw[0])
        return MpcResult(ok, status, iters, qp_s * 1e3, (time.perf_counter() - t0) * 1e3,
                         cost if ok else float("nan"), inputs, wrenches)

    def _solve_osqp(self, h: FloatArray, f: FloatArray, c: FloatArray, lo: FloatArray, hi: FloatArray
                    ) -> tuple[FloatArray | None, float, str, int, float]:
        """(x or None, cost, status, iterations, seconds in update()/setup() + solve())."""
        px = h.T[self._p_mask.T]
        ax = c.T[self._a_mask.T]
        if self._solver is None:
            p_csc = sp.csc_matrix((px, *self._pattern(self._p_mask)), shape=h.shape)
            a_csc = sp.csc_matrix((ax, *self._pattern(self._a_mask)), shape=c.shape)
            t1 = time.perf_counter()
            self._solver = osqp.OSQP()
            self._solver.setup(p_csc, f, a_csc, lo, hi, verbose=False, eps_abs=self.cfg.eps_abs,
                               eps_rel=self.cfg.eps_rel, max_iter=self.cfg.max_iter,
                               polishing=self.cfg.polishing, warm_starting=True, adaptive_rho=True)
        else:
            t1 = time.perf_counter()
            self._solver.update(q=f, l=lo, u=hi, Px=px, Ax=ax)
        res = self._solver.solve(raise_error=False)
        qp_s = time.perf_counter() - t1
        ok = res.info.status_val == 1 and res.x is not None
        x = res.x if ok else None
        return x, float(res.info.obj_val), str(res.info.status), int(res.info.iter), qp_s

    def _solve_daqp(self, h: FloatArray, f: FloatArray, c: FloatArray, lo: FloatArray, hi: FloatArray
                    ) -> tuple[FloatArray | None, float, str, int, float]:
        """The same scaled QP with DAQP: lo == hi rows as equalities, rows free on both sides dropped."""
        import daqp  # noqa: PLC0415 (only needed for solver "daqp")

        keep = (lo > -INF / 2) | (hi < INF / 2)
        a = np.ascontiguousarray(c[keep])
        bl = np.where(lo[keep] > -INF / 2, lo[keep], -DAQP_INF)
        bu = np.where(hi[keep] < INF / 2, hi[keep], DAQP_INF)
        sense = np.where(lo[keep] == hi[keep], 5, 0).astype(np.intc)
        hs = np.ascontiguousarray(0.5 * (h + h.T))
        t1 = time.perf_counter()
        x, fval, flag, info = daqp.solve(hs, np.ascontiguousarray(f), a, bu, bl, sense)
        qp_s = time.perf_counter() - t1
        status = DAQP_STATUS.get(int(flag), f"exitflag {int(flag)}")
        x = np.asarray(x) if flag == 1 else None
        return x, float(fval), status, int(info.get("iterations", -1)), qp_s

    @staticmethod
    def _pattern(mask: BoolArray) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """CSC (indices, indptr) of the nonzero pattern `mask` (m, n)."""
        rows, cols = np.nonzero(mask.T)  # column-major traversal
        indptr = np.zeros(mask.shape[1] + 1, dtype=np.int64)
        np.add.at(indptr, rows + 1, 1)
        return cols.astype(np.int64), np.cumsum(indptr)

    def _fallback_inputs(self, prob: MpcProblem) -> FloatArray:
        """Documented safe fallback: the previous solution shifted by one step if there is one, else
        gravity shared equally by the scheduled stance feet with zero moments; swing feet get zero."""
        k = self.cfg.horizon
        if self._last_inputs is not None:
            inputs = np.vstack([self._last_inputs[1:], self._last_inputs[-1:]])
        else:
            inputs = np.zeros((k, self.nu))
            for step in range(k):
                n_st = int(prob.contact[step].sum())
                for foot in range(2):
                    if prob.contact[step, foot] and n_st:
                        fz = self.cfg.mass * 9.81 / n_st
                        if self.cfg.model == 1:
                            inputs[step, foot * self.nf + 2] = fz / 2
                            inputs[step, foot * self.nf + 5] = fz / 2
                        else:
                            inputs[step, foot * self.nf + 2] = fz
        for step in range(k):
            for foot in range(2):
                if not prob.contact[step, foot]:
                    inputs[step, foot * self.nf:(foot + 1) * self.nf] = 0.0
        self._last_inputs = None
        return inputs

    def first_step_wrenches(self, u0: FloatArray, foot_yaw: FloatArray) -> FloatArray:
        """(2, 6) [F; M] at each foot point (world frame) from the first step's inputs."""
        out = np.zeros((2, 6))
        for foot in range(2):
            out[foot] = wrench_map(self.spec, foot_yaw[foot]) @ u0[foot * self.nf:(foot + 1) * self.nf]
        return out
