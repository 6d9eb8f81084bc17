"""Simplified rigid-body dynamics of the biped (Li & Nguyen, Section III-A, eq. (1)-(11), and the
discretisation of eq. (12)).

State x (13,) = [Theta (roll, pitch, yaw) rad, p_c (3,) m, omega (3,) rad/s world, p_c_dot (3,) m/s, g m/s^2].
Inputs per foot depend on the model (Fig. 2 of the paper):
- model 1: toe and heel points, a 3-D force at each: u_f = [F_toe (3), F_heel (3)]            (6 per foot)
- model 2: one point, 3-D force and 3-D moment:        u_f = [F (3), M (3)]                    (6 per foot)
- model 3: one point, 3-D force and moments My, Mz:     u_f = [F (3), My, Mz]                   (5 per foot)
All forces are ground reaction forces on the robot in the world frame; model-2/3 moments are expressed in the
foot's yaw frame (eq. (4)'s L, rotated by the foot yaw), so the formulation holds while turning. The inputs
are ordered per foot, [u_left, u_right], not [F_1, F_2, M_1, M_2] as in eq. (1).

Every model is written through a per-foot wrench map W_f (6, n_f): wrench [F; M] at the foot point (world
frame) = W_f u_f. Then the continuous dynamics (eq. (7)-(11)) are
    Theta_dot = R_z(psi)^T omega (eq. (5), small roll and pitch),  p_dot = v,
    omega_dot = I_G^-1 sum (r_i x F_i + M_i)  (H_dot ~= I_G omega_dot),  v_dot = sum F_i / m - g e_z,
with I_G = R_z I_b R_z^T (eq. (10)) and r_i = p_i - p_c.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from biped_core.arrays import FloatArray
from biped_sim.robot_model import robot_constants

N_STATE = 13
MODELS = (1, 2, 3)  # the simplified dynamics models of Section III-A
L_MAP = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # L (3, 2) of eq. (4): (My, Mz) -> 3-D moment


def skew(v: FloatArray) -> FloatArray:
    """(3, 3) cross-product matrix [v]x of v (3,): the (p_i - p_c)x of eq. (3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_z(psi: float) -> FloatArray:
    """(3, 3) rotation about z by psi (rad)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class ModelSpec:
    """Which simplified model, and the foot geometry it needs."""

    model: int = 3
    l_toe: float = robot_constants().l_toe  # m, toe ahead of the foot point (MJCF)
    l_heel: float = robot_constants().l_heel  # m, heel behind the foot point (MJCF)

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"model: {self.model!r} is not one of 1|2|3")

    @property
    def inputs_per_foot(self) -> int:
        return 5 if self.model == 3 else 6


def wrench_map(spec: ModelSpec, foot_yaw: float) -> FloatArray:
    """W_f (6, n_f): the foot's inputs -> [F (N); M (N m)] (world frame, about the foot point).

    Model 3: [I_3, 0; 0, R_z(foot_yaw) L], the foot's columns of D_1 and D_2 in eq. (2)-(4) before the
    lever arm; foot_yaw in rad. Also the J_w^T L of eq. (27) when the low level maps u to torques."""
    rz = rot_z(foot_yaw)
    n = spec.inputs_per_foot
    w = np.zeros((6, n))
    if spec.model == 3:
        w[:3, :3] = np.eye(3)
        w[3:, 3:] = rz @ L_MAP
    elif spec.model == 2:
        w[:3, :3] = np.eye(3)
        w[3:, 3:] = rz
    else:
        toe = rz @ np.array([spec.l_toe, 0.0, 0.0])
        heel = rz @ np.array([-spec.l_heel, 0.0, 0.0])
        w[:3, :3] = np.eye(3)
        w[:3, 3:] = np.eye(3)
        w[3:, :3] = skew(toe)
        w[3:, 3:] = skew(heel)
    return w


def continuous_a(yaw: float) -> FloatArray:
    """A_c(psi) (13, 13) of eq. (8) and (11), gravity as the 13th state; yaw psi in rad."""
    a = np.zeros((N_STATE, N_STATE))
    a[0:3, 6:9] = rot_z(yaw).T  # eq. (5): Theta_dot ~= R_z(psi)^T omega ((6) prints R_z, not R_z^T)
    a[3:6, 9:12] = np.eye(3)
    a[11, 12] = -1.0
    return a


def continuous_b(spec: ModelSpec, mass: float, inertia_body: FloatArray, yaw: float,
                 r_feet: FloatArray, foot_yaws: FloatArray) -> FloatArray:
    """B_c (13, 2 n_f) of eq. (9) and (11) for both feet.

    r_feet (2, 3): p_i - p_c in m (world); foot_yaws (2,) rad; inertia_body (3, 3) kg m^2.
    """
    rz = rot_z(yaw)
    inv_i = np.linalg.inv(rz @ inertia_body @ rz.T)  # I_G^-1, eq. (10)
    n = spec.inputs_per_foot
    b = np.zeros((N_STATE, 2 * n))
    for i in range(2):
        w = wrench_map(spec, foot_yaws[i])
        force_to_state = np.zeros((N_STATE, 6))
        force_to_state[6:9, :3] = inv_i @ skew(r_feet[i])
        force_to_state[6:9, 3:] = inv_i
        force_to_state[9:12, :3] = np.eye(3) / mass
        b[:, i * n:(i + 1) * n] = force_to_state @ w
    return b


def discretize(a: FloatArray, b: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretisation of eq. (12): A_d (13, 13) and B_d (13, n_u) of a (13, 13) and
    b (13, n_u) over dt s. A_c is nilpotent (A^3 = 0), so
    A_d = I + A dt + A^2 dt^2/2 and B_d = (I dt + A dt^2/2 + A^2 dt^3/6) B."""
    a2 = a @ a
    eye = np.eye(a.shape[0])
    ad = eye + a * dt + a2 * (dt**2 / 2.0)
    bd = (eye * dt + a * (dt**2 / 2.0) + a2 * (dt**3 / 6.0)) @ b
    return ad, bd


# --- batched forms: the same operations in the same order over stacks of feet and steps --------------------
# (np.matmul on stacks calls the same BLAS kernel per matrix as the 2-D products above, so every entry is
# bit-identical to the one-at-a-time functions; tests/test_mpc.py checks it)

def rot_z_stack(psi: FloatArray) -> FloatArray:
    """(..., 3, 3) rotations about z by psi (...,) rad: rot_z of each entry."""
    c, s = np.cos(psi), np.sin(psi)
    out = np.zeros((*np.shape(psi), 3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


def skew_stack(v: FloatArray) -> FloatArray:
    """(..., 3, 3) cross-product matrices of v (..., 3): skew of each vector."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def wrench_maps(spec: ModelSpec, foot_yaws: FloatArray) -> FloatArray:
    """(..., 6, n_f) wrench maps W_f of wrench_map for foot yaws (...,) rad."""
    rz = rot_z_stack(foot_yaws)
    w = np.zeros((*np.shape(foot_yaws), 6, spec.inputs_per_foot))
    w[..., :3, :3] = np.eye(3)
    if spec.model == 3:
        w[..., 3:, 3:] = rz @ L_MAP
    elif spec.model == 2:
        w[..., 3:, 3:] = rz
    else:
        w[..., :3, 3:] = np.eye(3)
        w[..., 3:, :3] = skew_stack(rz @ np.array([spec.l_toe, 0.0, 0.0]))
        w[..., 3:, 3:] = skew_stack(rz @ np.array([-spec.l_heel, 0.0, 0.0]))
    return w


def discrete_steps(spec: ModelSpec, mass: float, inertia_body: FloatArray, yaw: float, r_feet: FloatArray,
                   foot_yaws: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """A_d (13, 13) and B_d (k, 13, 2 n_f) of every horizon step (eq. (12)): discretize(continuous_a(yaw),
    continuous_b(..., r_feet[i], foot_yaws[i]), dt) for i < k, in one pass. r_feet (k, 2, 3) m; foot_yaws
    (k, 2) rad; yaw rad (A_c's and I_G's); dt s."""
    k, n = foot_yaws.shape[0], spec.inputs_per_foot
    rz = rot_z(yaw)
    inv_i = np.linalg.inv(rz @ inertia_body @ rz.T)  # I_G^-1, eq. (10)
    force_to_state = np.zeros((k, 2, N_STATE, 6))
    force_to_state[..., 6:9, :3] = inv_i @ skew_stack(r_feet)
    force_to_state[..., 6:9, 3:] = inv_i
    force_to_state[..., 9:12, :3] = np.eye(3) / mass
    b_feet = force_to_state @ wrench_maps(spec, foot_yaws)  # (k, 2, 13, n_f)
    b_c = b_feet.transpose(0, 2, 1, 3).reshape(k, N_STATE, 2 * n)
    a = continuous_a(yaw)
    a2 = a @ a
    eye = np.eye(N_STATE)
    ad = eye + a * dt + a2 * (dt**2 / 2.0)
    bd = (eye * dt + a * (dt**2 / 2.0) + a2 * (dt**3 / 6.0)) @ b_c
    return ad, bd
