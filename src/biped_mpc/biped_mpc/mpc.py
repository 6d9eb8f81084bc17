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

DAQP solves it by default (MpcConfig.solver "daqp"; dual active set, exact up to round-off, cold each call):
biped_mpc.stance_qp builds the same QP over the stance feet's inputs only (a swing foot's are 0) by
recursions and hands it to DAQP as a least-distance problem, several times faster than OSQP, and exact
(README Benchmarks, `biped bench mpc`).
MpcConfig.solver "osqp" sets the problem structure up once, then updates values and warm-starts each call
(ADMM: its answer is within eps of the optimum, its iteration count has a long tail on this ill-conditioned
QP). MpcConfig.solver "osqp_sparse" gives OSQP the same QP before condensing (biped_mpc.sparse_qp: the
states as variables, the dynamics as equality rows), the form ADMM is made for.
The structure is built once and only what changes is filled in each tick (biped_mpc.qp_build).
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

from biped_mpc.dynamics import MODELS, N_STATE, ModelSpec, discrete_steps, wrench_map
from biped_mpc.qp_build import INF, CondensedQp, FootConstraints
from biped_mpc.sparse_qp import SparseMpcQp
from biped_mpc.stance_qp import StanceQp

__all__ = ["INF", "SOLVERS", "ConvexMpc", "MpcConfig", "MpcProblem", "MpcResult"]
SOLVERS = ("osqp", "daqp", "osqp_sparse")
_ROBOT = robot_constants()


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
    solver: str = param("daqp", "", "QP solver: daqp (the condensed QP, exact dual active set, cold), osqp "
                        "(the condensed QP, warm-started ADMM, set up once) or osqp_sparse (OSQP on the "
                        "non-condensed sparse QP, states as variables, set up once, warm-started)",
                        choices=SOLVERS, name="qp_solver")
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
                   (setup() + solve() on the first call); DAQP: the factorisation of H, the LDP transform
                   and daqp.solve() (stance_qp.StanceQp.solve_ldp). Not included: building H, f, C and
                   copying them into the solver's layout.
    update_time_ms the whole ConvexMpc.solve: QP build + solve_time_ms + unpacking (and the fallback).
    iterations is the solver's own count (OSQP ADMM iterations, DAQP active-set iterations).
    """

    success: bool
    status: str
    iterations: int
    solve_time_ms: float  # QP solver calls only (wall): OSQP update() + solve() / DAQP's LDP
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
        self.feet = FootConstraints(cfg.mu, cfg.fz_min, cfg.fz_max, cfg.l_toe, cfg.l_heel, cfg.torque_limit,
                                    cfg.torque_constraint, self.spec)
        self._rows_per_foot = self.feet.rows
        self.n_con = cfg.horizon * 2 * self._rows_per_foot
        self._qp = CondensedQp(cfg.horizon, cfg.dt, cfg.mass, self.inertia, self.q_diag, self.r_diag,
                               self.scale, self.feet)
        self._p_mask = np.triu(np.ones((self.n_var, self.n_var), dtype=bool))
        self._a_mask = self._constraint_mask()
        self._solver: osqp.OSQP | None = None
        self._sparse = SparseMpcQp(cfg.horizon, cfg.dt, cfg.mass, self.inertia, self.q_diag, self.r_diag,
                                   self.scale, self.feet, self._osqp_settings()) \
            if cfg.solver == "osqp_sparse" else None
        self._stance = StanceQp(cfg.horizon, cfg.dt, cfg.mass, self.inertia, self.q_diag, self.r_diag,
                                self.scale, self.feet) if cfg.solver == "daqp" else None
        self._last_inputs: FloatArray | None = None

    def _osqp_settings(self) -> dict[str, object]:
        cfg = self.cfg
        return dict(eps_abs=cfg.eps_abs, eps_rel=cfg.eps_rel, max_iter=cfg.max_iter, polishing=cfg.polishing,
                    warm_starting=True, adaptive_rho=True)

    # --- the QP data --------------------------------------------------------------------------------------
    def condense(self, prob: MpcProblem) -> tuple[FloatArray, FloatArray]:
        """A_qp (13k, 13) and B_qp (13k, k n_u) of eq. (20): A_d from the average reference yaw, B_d of each
        step from that step's foot positions (eq. (12)), discretised over cfg.dt s. Copies."""
        a_qp, b_qp = self._qp.condense(prob.yaw_avg, prob.r_feet, prob.foot_yaw)
        return a_qp.copy(), b_qp.copy()

    def qp_matrices(self, prob: MpcProblem
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Scaled QP data of eq. (21)-(25): H (n, n), f (n,), C (m, n), lower (m,), upper (m,) in the variable
        z = U / scale (n = k n_u inputs, m constraint rows). Copies (the solver's own buffers are reused)."""
        h, f, c, lo, hi = self._build(prob)
        return h, f, c.copy(), lo, hi

    def _build(self, prob: MpcProblem) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        return self._qp.build(prob.x0, prob.x_ref, prob.contact, prob.r_feet, prob.foot_yaw,
                              prob.leg_jacobians, prob.yaw_avg, prob.disturbance)

    def _constraint_mask(self) -> BoolArray:
        """The structural nonzeros of C (m, n): its pattern at a generic yaw and random Jacobians."""
        k = self.cfg.horizon
        self._qp.constraints(np.full((k, 2), 0.3), np.random.default_rng(0).normal(size=(2, 6, 5)),
                             np.ones((k, 2), bool))
        mask: BoolArray = self._qp.c != 0.0
        return mask

    # --- solve -------------------------------------------------------------------------------------------
    def solve(self, prob: MpcProblem) -> MpcResult:
        """Build and solve one MPC update. Never returns non-finite wrenches."""
        t0 = time.perf_counter()
        predicted = np.zeros((0, N_STATE))
        w_maps = None
        if self._stance is not None:
            st = self._stance.solve(prob.x0, prob.x_ref, prob.contact, prob.r_feet, prob.foot_yaw,
                                    prob.leg_jacobians, prob.yaw_avg, prob.disturbance)
            x, cost, status, iters, qp_s = st.z, st.cost, st.status, st.iterations, st.solve_s
            w_maps = st.w_maps
        elif self._sparse is not None:
            sol = self._sparse.solve(prob.x0, prob.x_ref, prob.contact, prob.r_feet, prob.foot_yaw,
                                     prob.leg_jacobians, prob.yaw_avg, prob.disturbance)
            x, cost, status, iters, qp_s = sol.z, sol.cost, sol.status, sol.iterations, sol.solve_s
            if sol.states is not None:
                predicted = sol.states
        else:
            h, f, c, lo, hi = self._build(prob)
            x, cost, status, iters, qp_s = self._solve_osqp(h, f, c, lo, hi)
        ok = x is not None and bool(np.all(np.isfinite(x)))
        k = self.cfg.horizon
        if ok:
            inputs = (x * self.scale).reshape(k, self.nu)
            if self._stance is None:  # (DAQP's swing inputs are not variables: exactly 0)
                # eq. (16) exactly: OSQP meets the l = u = 0 bounds of a swing foot only to eps_prim (~1e-6 N)
                inputs[~np.repeat(prob.contact.astype(bool), self.nf, axis=1)] = 0.0
            self._last_inputs = inputs
        else:
            inputs = self._fallback_inputs(prob)
        if w_maps is not None:  # the first step's wrench maps are at hand
            wrenches = (w_maps[0] @ inputs[0].reshape(2, self.nf, 1))[..., 0]
        else:
            wrenches = self.first_step_wrenches(inputs[0], prob.foot_yaw[0])
        return MpcResult(ok, status, iters, qp_s * 1e3, (time.perf_counter() - t0) * 1e3,
                         cost if ok else float("nan"), inputs, wrenches,
                         predicted if ok else np.zeros((0, N_STATE)))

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
            self._solver.setup(p_csc, f, a_csc, lo, hi, verbose=False, **self._osqp_settings())
        else:
            t1 = time.perf_counter()
            self._solver.update(q=f, l=lo, u=hi, Px=px, Ax=ax)
        res = self._solver.solve(raise_error=False)
        qp_s = time.perf_counter() - t1
        ok = res.info.status_val == 1 and res.x is not None
        x = res.x if ok else None
        return x, float(res.info.obj_val), str(res.info.status), int(res.info.iter), qp_s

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

    def predicted_states(self, prob: MpcProblem, inputs: FloatArray) -> FloatArray:
        """(k, 13) the states x_1..x_k the model predicts for ``inputs`` (k, n_u) (MpcResult.inputs) from
        prob.x0: x_(i+1) = A_d x_i + B_i u_i + d_i (eq. (12), (14); d_i the problem's disturbance), the
        X of eq. (20) stepped through instead of condensed. For display (the live view's predicted CoM
        path, x[:, 3:6]); the solve does not use it."""
        a_d, b_d = discrete_steps(self.spec, self.cfg.mass, self.inertia, prob.yaw_avg, prob.r_feet,
                                  prob.foot_yaw, self.cfg.dt)
        k = self.cfg.horizon
        out = np.zeros((k, N_STATE))
        x = np.asarray(prob.x0, float)
        for i in range(k):
            x = a_d @ x + b_d[i] @ inputs[i]
            if prob.disturbance is not None:
                x = x + prob.disturbance[i]
            out[i] = x
        return out

    def first_step_wrenches(self, u0: FloatArray, foot_yaw: FloatArray) -> FloatArray:
        """(2, 6) [F; M] at each foot point (world frame) from the first step's inputs."""
        out = np.zeros((2, 6))
        for foot in range(2):
            out[foot] = wrench_map(self.spec, foot_yaw[foot]) @ u0[foot * self.nf:(foot + 1) * self.nf]
        return out
