"""State estimator: orientation from the IMU, position and velocity from a linear Kalman filter that fuses
the IMU acceleration with the leg kinematics of the stance feet (the MIT Cheetah 3 estimator, Bledt et al.
2018; not part of Li & Nguyen, whose simulation feeds the controller the true state).

KF state s (12,) = [p (3) m, v (3) m/s, p_left_foot (3) m, p_right_foot (3) m], world frame.
Process (dt s, a = R f_imu + g the world acceleration from the accelerometer's specific force f_imu):
    p+ = p + v dt + a dt^2/2,  v+ = v + a dt,  feet+ = feet    (foot noise raised while the foot swings)
dt spans the ticks since the last update (one tick in lockstep; several when a realtime graph skips states,
at most MAX_GAP_TICKS), the process noise Q summed over them.
Measurements per foot i (6,): p_i - p = R r_i(q)  (kinematics) and, for a stance foot, -v = v_rel,i(q, dq,
omega) (the foot is at rest). Swing feet get a large measurement noise, so only stance feet anchor the body;
so does a scheduled stance foot whose velocity innovation fails a chi-square gate (it has not landed yet, or
it slips): a moving foot taken as an anchor biases the velocity estimate. The gate uses the filter's own
velocity covariance, so a filter that is unsure of its velocity still accepts the feet and converges. No
height or terrain measurement is used: the estimator knows nothing of the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from biped_core.arrays import FloatArray
from biped_core.config import param
from biped_core.ticks import PHYSICS_DT

from biped_mpc.kinematics import BipedKinematics
from biped_mpc.small_linalg import solve
from biped_mpc.state import BodyEstimate, quat_to_rot

GRAVITY = np.array([0.0, 0.0, -9.81])
MAX_GAP_TICKS = 30  # the longest predict (ticks since the last update); one MPC period


@dataclass(frozen=True)
class EstimatorConfig:
    """estimator_node's Kalman filter."""

    dt: float = PHYSICS_DT  # s, sensor period (one tick)
    accel_noise: float = param(0.5, "m/s^2", "std of the IMU acceleration (process noise)")
    foot_noise_stance: float = param(0.002, "m/sqrt(s)", "foot random walk in stance")
    foot_noise_swing: float = param(10.0, "m/sqrt(s)", "foot random walk in swing")
    kin_pos_noise: float = param(0.003, "m", "std of the foot-position kinematics measurement")
    kin_vel_noise: float = param(0.05, "m/s", "std of the stance-foot velocity measurement")
    swing_noise_scale: float = param(1e4, "", "measurement std multiplier for swing feet")
    # a foot outside the gate is not trusted as an anchor this tick (it has not landed yet, or it slips)
    slip_gate: float = param(16.3, "", "chi-square gate (3 dof, 99.9 %) on a stance foot's velocity "
                             "innovation")

    def __post_init__(self) -> None:
        if self.dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {self.dt}")


def mahalanobis3(p: list[list[float]], noise: float, x: list[float]) -> float:
    """x^T (P + noise I)^-1 x for a 3x3 symmetric positive definite P (nested lists, its upper triangle
    read), noise >= 0 and x (3,), by a Cholesky factor in Python floats (numpy's per-call overhead is most
    of a 3x3 solve); inf when P + noise I is not positive definite (a gate then rejects)."""
    a, b, c = p[0][0] + noise, p[0][1], p[0][2]
    d, e, f = p[1][1] + noise, p[1][2], p[2][2] + noise
    if a <= 0.0:
        return math.inf
    l00 = math.sqrt(a)
    l10, l20 = b / l00, c / l00
    d11 = d - l10 * l10
    if d11 <= 0.0:
        return math.inf
    l11 = math.sqrt(d11)
    l21 = (e - l20 * l10) / l11
    d22 = f - l20 * l20 - l21 * l21
    if d22 <= 0.0:
        return math.inf
    l22 = math.sqrt(d22)
    y0 = x[0] / l00
    y1 = (x[1] - l10 * y0) / l11
    y2 = (x[2] - l20 * y0 - l21 * y1) / l22
    return y0 * y0 + y1 * y1 + y2 * y2


class StateEstimator:
    """Linear KF for trunk position/velocity; orientation and rate taken from the IMU."""

    def __init__(self, cfg: EstimatorConfig, kinematics: BipedKinematics) -> None:
        self.cfg = cfg
        self.kin = kinematics
        self.h = np.zeros((12, 12))
        for i in range(2):
            self.h[6 * i:6 * i + 3, 0:3] = -np.eye(3)
            self.h[6 * i:6 * i + 3, 6 + 3 * i:9 + 3 * i] = np.eye(3)
            self.h[6 * i + 3:6 * i + 6, 3:6] = np.eye(3)
        self.s = np.zeros(12)
        self.p = np.eye(12) * 1e-4
        self.initialized = False
        self.last_tick: int | None = None  # the tick of the last update (the predict spans the ticks since)
        # per-tick constant: the process noise's diagonal Q (12,) by whether each foot is firm (trust 1)
        foot_q = (cfg.foot_noise_swing**2 * cfg.dt, cfg.foot_noise_stance**2 * cfg.dt)  # swing, stance
        self._q_procs: dict[tuple[bool, bool], FloatArray] = {}
        for firm in ((False, False), (False, True), (True, False), (True, True)):
            q_proc = np.zeros(12)
            q_proc[0:3] = 1e-8
            q_proc[3:6] = (cfg.accel_noise * cfg.dt) ** 2
            q_proc[6:9], q_proc[9:12] = foot_q[firm[0]], foot_q[firm[1]]
            self._q_procs[firm] = q_proc

    def reset(self, position: FloatArray, feet: FloatArray) -> None:
        """Initial state: trunk at `position` (3,) m at rest, feet at `feet` (2, 3) m."""
        self.s[:] = 0.0
        self.s[0:3] = position
        self.s[6:12] = feet.reshape(-1)
        self.p = np.eye(12) * 1e-6
        self.initialized = True

    def update(self, tick: int, q: FloatArray, dq: FloatArray, imu_quat: FloatArray, gyro: FloatArray,
               accel: FloatArray, contact: FloatArray, initial_height: float = 0.5) -> BodyEstimate:
        """One filter step. q (10,) rad, dq (10,) rad/s; imu_quat (4,) wxyz; gyro (3,) rad/s and accel (3,)
        m/s^2, body frame; contact (2,) trust in [0, 1] that each foot is a fixed anchor (0: swing, 1: firm
        stance)."""
        cfg = self.cfg
        rot = quat_to_rot(imu_quat)
        omega = rot @ gyro
        rel, vrel = self.kin.relative_feet(imu_quat, q, omega, dq)  # (2, 3) foot - trunk, foot velocity
        if not self.initialized:
            base = np.array([0.0, 0.0, initial_height])
            self.reset(base, rel + base)
        ax, ay, az = (rot @ accel + GRAVITY).tolist()  # the world acceleration
        # the predict spans every tick since the last update: a graph that cannot keep up (realtime) skips
        # states, and a filter stepping one tick per update would integrate only part of the motion (the
        # trunk's position lagging by the skipped share, the MPC then walking that much faster)
        last = self.last_tick
        gap = 1 if last is None or tick <= last else min(tick - last, MAX_GAP_TICKS)
        self.last_tick = tick
        # Python floats from here to the matrices (the same doubles, without numpy's per-call overhead)
        dt = cfg.dt * gap  # (exactly cfg.dt for one tick)
        s = self.s.tolist()
        # predict: s+ = A s + B a (p + v dt + a dt^2/2, v + a dt, feet held)
        h2 = dt**2 / 2
        s[0:6] = [s[0] + dt * s[3] + h2 * ax, s[1] + dt * s[4] + h2 * ay, s[2] + dt * s[5] + h2 * az,
                  s[3] + dt * ax, s[4] + dt * ay, s[5] + dt * az]
        trust = [min(max(c, 0.0), 1.0) for c in np.asarray(contact, float).tolist()]  # np.clip's operations
        p_vv = self.p[3:6, 3:6].tolist()
        vx, vy, vz = s[3:6]
        (rx0, ry0, rz0), (rx1, ry1, rz1) = rel.tolist()
        (ux0, uy0, uz0), (ux1, uy1, uz1) = vrel.tolist()
        vrels = ((ux0, uy0, uz0), (ux1, uy1, uz1))
        for i in range(2):  # Mahalanobis gate of the "foot at rest" measurement -v = v_rel,i
            if trust[i] > 0.0:
                ux, uy, uz = vrels[i]
                noise = (cfg.kin_vel_noise / max(trust[i], 1e-3)) ** 2
                if mahalanobis3(p_vv, noise, [-ux - vx, -uy - vy, -uz - vz]) > cfg.slip_gate:
                    trust[i] = 0.0
        # P+ = A P A^T + Q, with A = I + dt [rows p, columns v]: the two products as row and column updates
        p = self.p  # (a fresh array every tick: updated in place)
        p[0:3] += dt * p[3:6]
        p[:, 0:3] += dt * p[:, 3:6]
        q_proc = self._q_procs[trust[0] >= 1.0, trust[1] >= 1.0]  # the diagonal, per tick
        p.reshape(144)[::13] += q_proc if gap == 1 else q_proc * gap  # random walks: variances add up
        # correct: z = [rel_0, -vrel_0, rel_1, -vrel_1], H s = [f_0 - p, v, f_1 - p, v]
        px, py, pz = s[0:3]
        innov = np.array([rx0 - (s[6] - px), ry0 - (s[7] - py), rz0 - (s[8] - pz),
                          -ux0 - vx, -uy0 - vy, -uz0 - vz,
                          rx1 - (s[9] - px), ry1 - (s[10] - py), rz1 - (s[11] - pz),
                          -ux1 - vx, -uy1 - vy, -uz1 - vz])
        k = [1.0 + (1.0 - tr) * cfg.swing_noise_scale for tr in trust]
        r_diag = np.array([(cfg.kin_pos_noise * k[0]) ** 2] * 3 + [(cfg.kin_vel_noise * k[0]) ** 2] * 3
                          + [(cfg.kin_pos_noise * k[1]) ** 2] * 3 + [(cfg.kin_vel_noise * k[1]) ** 2] * 3)
        hp = self.h @ p  # (the left product of H P H^T: computed once, used twice)
        s_mat = hp @ self.h.T
        s_mat.reshape(144)[::13] += r_diag
        gain = solve(s_mat, hp).T
        self.s = np.array(s) + gain @ innov
        p -= gain @ hp  # (I - K H) P
        self.p = 0.5 * (p + p.T)
        contact_flags = np.array([tr > 0.5 for tr in trust])
        return BodyEstimate(tick, self.s[0:3].copy(), np.asarray(imu_quat, float).copy(), self.s[3:6].copy(),
                            omega, np.asarray(q, float).copy(), np.asarray(dq, float).copy(),
                            contact_flags, "kf")
