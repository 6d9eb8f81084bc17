"""The legs' share of the angular momentum, predicted over the MPC horizon from the planned foot motion.

The single rigid body of Li & Nguyen's model (eq. (1)-(4), H_dot ~= I_G omega_dot) ignores the legs. With
legs of 1 kg each against a trunk of 0.05 kg m^2 in pitch, a leg swung forward turns the trunk back by more
than its own angle: about the CoM the total angular momentum obeys dh/dt = sum_i r_i x F_i + M_i (the ground
wrenches), and
    h = I_c omega + h_legs,   h_legs = A_G,ang[:, legs] dq_legs      (BipedKinematics.centroidal_legs)
with I_c the composite inertia (joints locked; 0.19 kg m^2 in pitch at home, the trunk alone 0.05), so the
trunk's omega changes by -I_c^-1 (h_legs(t_(i+1)) - h_legs(t_i)) over MPC step i beyond what the wrenches
cause (checked in MuJoCo: I_c omega + h_legs stays constant to 0.003 N m s through a hop's flight). In a
hop's flight this is the whole pitch excursion (the legs swing forward, the trunk pitches down); while
running, the legs' opposed swing yaws the trunk. The planner passes the increments to the MPC as a known
disturbance (MpcProblem.disturbance).

Prediction: every leg's joint velocity at the horizon's step boundaries is dq_leg = J_leg^+ [v_rel; 0], the
least-squares joint rates (J_leg (6, 5) at the current configuration) giving the foot the planned velocity
relative to the trunk, v_rel = v_foot - (v_ref + omega_ref x (p_foot - p_c)), with v_foot = 0 for a stance
foot and the swing trajectory's velocity (biped_gait.swing) for a swing foot; the foot's angular velocity
relative to the trunk is taken as 0. The configuration (A_G, J) is held at its current value over the horizon.
The same plan gives h at t_0, so the increments are those the plan itself causes.

In flight (an MPC step with no foot in stance at its start or its end: a hop's or a run's flight) no ground
wrench acts and h stays constant exactly, while the feet follow their world-frame curves (the low level
tracks p_foot_d in the world). A trunk turning at omega then drags the legs: relative to the trunk each foot
moves by -omega x r (r = foot - CoM), which adds G [r]x omega to h_legs (G = A_G,leg J_leg^+, the (3, 3)
map of a foot's relative velocity to h). So
    h = I_f omega + sum_f G_f (v_foot - v_c),   I_f = I_c + sum_f G_f [r_f]x        (`flight_inertia`)
and over a flight step the trunk's omega changes by -I_f^-1 of the change of sum_f G_f (v_foot - v_c).
I_f is the trunk's inertia with the feet held on their paths: 0.07 kg m^2 in pitch at home against I_c's
0.19, so a hop's flight pitches the trunk ~2.7x more than the I_c form predicts, as MuJoCo shows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
from biped_core.arrays import FloatArray, IntArray


def leg_angular_momentum(ag_legs: FloatArray, jacobians: FloatArray, cols: Sequence[IntArray],
                         foot_rel_vel: FloatArray) -> FloatArray:
    """(n, 3) h_legs (N m s) for n samples of both feet's velocity relative to the trunk, foot_rel_vel
    (n, 2, 3) m/s (the foot's relative angular velocity taken as 0) or (n, 2, 6) full twists [v; w], with
    jacobians (2, 6, 5) and ag_legs (3, 10) at the current configuration: h = A_G,leg J_leg^+ twist."""
    dim = foot_rel_vel.shape[-1]
    out = np.zeros((foot_rel_vel.shape[0], 3))
    for f in range(2):
        maps = ag_legs[:, cols[f]] @ np.linalg.pinv(jacobians[f])[:, :dim]  # (3, dim): relative twist -> h
        out += foot_rel_vel[:, f] @ maps.T
    return out


def omega_increments(h_legs: FloatArray, inertia_world: FloatArray) -> FloatArray:
    """(k, 3) rad/s: -I_w^-1 (h_(i+1) - h_i) for h_legs (k + 1, 3) at the step boundaries, inertia (3, 3)."""
    # cast: numpy's stubs type linalg.solve of float64 arrays as floating[Any]; the result is float64
    return cast(FloatArray, -np.linalg.solve(inertia_world, np.diff(h_legs, axis=0).T).T)


def attitude_increments(h_legs: FloatArray, inv_inertia: FloatArray, substeps: int, dt: float,
                        rz: FloatArray) -> FloatArray:
    """(k, 3) rad: the trunk's roll/pitch/yaw change within each MPC step from the legs' momentum changing
    inside it, -R_z^T I_w^-1 int_(t_i)^(t_(i+1)) (h(tau) - h(t_i)) dtau (Theta_dot = R_z^T omega, eq. (5)),
    by composite Simpson over `substeps` (even, >= 2) intervals of each dt (s) step.

    h_legs (k substeps + 1, 3) N m s at t + j dt / substeps; inv_inertia (k, 3, 3) the inverse inertia of
    each step (1/(kg m^2), world axes); rz (3, 3) R_z(yaw). The omega increments (`omega_increments` on the
    step boundaries, every substeps-th sample) move omega at the step's end, which the model's A_d turns into
    attitude from the next step on; this is the share of the step itself: a hop's feet start their swing
    halfway through the lift-off step and pitch the trunk in its second half."""
    if substeps < 2 or substeps % 2:
        raise ValueError(f"substeps must be even and >= 2, got {substeps}")
    k = (h_legs.shape[0] - 1) // substeps
    w = np.ones(substeps + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    w *= dt / substeps / 3.0  # Simpson weights of one step, sum dt
    out = np.zeros((k, 3))
    for i in range(k):
        seg = h_legs[i * substeps:(i + 1) * substeps + 1]
        integral = w @ (seg - seg[0])  # (3,) N m s^2
        out[i] = -rz.T @ (inv_inertia[i] @ integral)
    return out


def flight_inertia(ag_legs: FloatArray, jacobians: FloatArray, cols: Sequence[IntArray], r_feet: FloatArray,
                   inertia_c: FloatArray) -> FloatArray:
    """(3, 3) kg m^2, I_f = I_c + sum_f G_f [r_f]x (module docstring): the trunk's inertia in flight with the
    feet moving along world-frame paths. ag_legs (3, 10) and jacobians (2, 6, 5) as in
    `leg_angular_momentum`; r_feet (2, 3) m, foot minus CoM; inertia_c (3, 3) the composite inertia."""
    out = inertia_c.copy()
    for f in range(2):
        g = ag_legs[:, cols[f]] @ np.linalg.pinv(jacobians[f])[:, :3]  # (3, 3): relative foot velocity -> h
        r = r_feet[f]
        out += g @ np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return out
