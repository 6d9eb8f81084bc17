"""The MPC node's core: gait schedule + reference trajectory + foot placement + the convex MPC.

Every MPC tick (30 ms of sim time) `update()` takes the state estimate, the filtered velocity command
(vx, vy in the body yaw frame, m/s; wz rad/s) and the desired posture (roll, pitch rad) and returns a Plan:
the first step's foot wrenches and the swing timing/targets for the low-level controller.

Reference (Section III-B): over the horizon i = 1..k, yaw_i = yaw_des + wz i dt (yaw_des the yaw-rate command
integrated, clamped to 0.3 rad from the yaw), v_i = R_z(yaw_i) [vx, vy, 0], p_i = p_des + sum v dt in x, y
with p_des the command integrated over time (clamped to 0.1 m from p) or, while standing (every step of the
horizon in double stance), the centre of the two feet (after a walk the integrated command can lie outside
them); z_i = ground + height where ground is the mean height of the scheduled stance feet as estimated from
kinematics (blind: no terrain map); roll/pitch from the posture command plus an integral of the roll/pitch
error (the legs' weight, absent from the model, otherwise leaves a steady offset); omega_i = [0, 0, wz].
The legs' planned motion enters the MPC as a known disturbance of the trunk's angular velocity
(biped_mpc.leg_momentum, PlannerConfig.leg_momentum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from biped_core.arrays import FloatArray
from biped_core.config import nested, param
from biped_gait.capture import (
    capture_correction,
    capture_target,
    correction_crossing_limit,
    crossing_limit,
)
from biped_gait.gait import GAITS, GaitScheduler, make_pattern
from biped_gait.swing import (
    FootPlacementConfig,
    SwingConfig,
    foot_placement,
    swing_config_for_gait,
    swing_samples,
)

from biped_mpc.dynamics import rot_z
from biped_mpc.kinematics import LEGS, BipedKinematics, LegState
from biped_mpc.leg_momentum import (
    attitude_increments,
    flight_inertia,
    leg_angular_momentum,
    omega_increments,
)
from biped_mpc.mpc import ConvexMpc, MpcConfig, MpcProblem, MpcResult
from biped_mpc.state import BodyEstimate, Plan, rot_to_rpy, yaw_of

FRACTIONAL_CONTACT = ("off", "double", "all")


@dataclass(frozen=True)
class PlannerConfig:
    """mpc_node's planner: the MPC, the foot placement, the swing curve and the reference."""

    mpc: MpcConfig = nested(MpcConfig)
    placement: FootPlacementConfig = nested(FootPlacementConfig)
    swing: SwingConfig = nested(SwingConfig)
    gait: str = param("stand", "", "gait at start; changes at run time on /gait_cmd", choices=GAITS)
    cycle_time: float = param(0.30, "s", "gait cycle")
    height: float = param(0.50, "m", "trunk CoM above the stance feet, in [0.3, 0.6]")
    max_position_lead: float = param(0.10, "m", "clamp of the position reference around the estimate, x y")
    # integral action on roll and pitch: the simplified model ignores the legs, so a posture held away
    # from upright needs a moment the model does not predict; the reference is shifted by Ki * integral
    attitude_ki: float = param(2.0, "1/s", "integral action on roll and pitch (the legs' weight is outside "
                               "the model)")
    # fast walking needs a large clamp, too large a one lets the forward hop fall
    # (scripts/pitch_integral_vs_speed.py; figures in docs/NOTES.md)
    attitude_int_limit: float = param(0.2, "rad", "clamp of the roll/pitch integral's reference shift")
    max_yaw_lead: float = param(0.3, "rad", "clamp of the yaw reference around the estimate")
    # each step loses some momentum (swing-leg impact, the legs' mass the model ignores), which a
    # proportional placement gain alone leaves as a speed deficit
    placement_ki: float = param(0.1, "m/(m/s s)", "integral of the velocity error in the foot placement")
    placement_int_limit: float = param(0.08, "m", "clamp of that integral's placement shift")
    leg_momentum: bool = param(True, "", "give the MPC the trunk rotation the planned leg motion causes "
                               "(biped_mpc/leg_momentum.py)")
    flight_inertia: bool = param(True, "", "in flight steps that rotation uses the trunk's inertia with the "
                                 "feet on their world paths, I_c + sum G [r]x (biped_mpc/leg_momentum.py), "
                                 "not the composite I_c")
    # in every step: walk_2p0's roll max 4.6 -> 7.2 deg; in flight the momentum is conserved exactly
    leg_momentum_substeps: int = param(4, "", "samples of the legs' planned momentum within each flight "
                                       "step (even; 0: the step boundaries only): the attitude change the "
                                       "legs cause inside it enters the MPC too "
                                       "(leg_momentum.attitude_increments)")
    # a single foot lifting off (run) would have to push its whole share of the robot's impulse in half a
    # step: it meets fz_max and the knee's torque limit (run_2p5 ramped to 2.6 m/s: 52 samples of the knee
    # on the clamp against 19, pitch 44 deg), two feet share it
    fractional_contact: str = param("double", "", "a step with a lift-off inside it (the hop's, at 0.225 s "
                                    "of its 0.30 s cycle, in the MPC's 30 ms steps) is planned as stance for "
                                    "its share of the step only (MpcProblem.contact_fraction): off, double "
                                    "(only steps both feet begin in stance: the hop's lift-off) or all",
                                    choices=FRACTIONAL_CONTACT)

    def __post_init__(self) -> None:
        make_pattern(self.gait, self.cycle_time)
        if self.fractional_contact not in FRACTIONAL_CONTACT:
            raise ValueError(f"fractional_contact: {self.fractional_contact!r} is not one of "
                             f"{'|'.join(FRACTIONAL_CONTACT)}")
        if self.leg_momentum_substeps < 0 or self.leg_momentum_substeps % 2:
            raise ValueError(f"leg_momentum_substeps must be 0 or even > 0, got {self.leg_momentum_substeps}")
        if not 0.3 <= self.height <= 0.6:
            raise ValueError(f"height must be in [0.3, 0.6] m, got {self.height}")


def contact_fractions(shares: FloatArray, double_only: bool) -> FloatArray:
    """(k, 2) MpcProblem.contact_fraction from the schedule's stance shares (k, 2) in [0, 1] of each step
    (GaitScheduler.stance_fractions): as they are, or with `double_only` the shares of steps that both feet
    begin in stance, and 1 for a stance foot in any other step (planned as stance for the whole step, as
    without fractions)."""
    out = shares.copy()
    if double_only:
        single = ~((shares[:, 0] > 0) & (shares[:, 1] > 0))
        out[single] = np.where(shares[single] > 0, 1.0, 0.0)
    return out


def clamped_integral(integral: FloatArray, gain: float, error: FloatArray, dt: float,
                     limit: float) -> FloatArray:
    """integral + gain error dt, clamped to [-limit, limit] per element: the planner's roll/pitch reference
    shift (gain 1/s, error rad -> rad) and foot-placement shift (gain m/(m/s s), error m/s -> m).

    Shapes: integral, error (n,); dt s. Not an equation of the paper: the model ignores the legs' weight and
    the momentum each step loses, which proportional terms alone leave as steady offsets.
    """
    return np.clip(integral + gain * error * dt, -limit, limit)


def desired_position(p_des: FloatArray | None, position: FloatArray, yaw: float, cmd: FloatArray,
                     elapsed: float | None, support_centre: FloatArray | None,
                     max_lead: float) -> FloatArray:
    """(2,) m, world x, y the CoM reference starts from: the previous p_des (2,) moved by the velocity
    command over `elapsed` s (cmd (3,) [vx, vy m/s in the yaw frame, wz rad/s], rotated by `yaw` rad), so the
    mean velocity tracks the command; `support_centre` (2,) instead when standing (given: every step of the
    horizon in double stance), since after a walk the integrated command can lie outside the feet; then
    clamped to `max_lead` m of `position` (3,) in x and y. The first call (p_des or elapsed None) starts at
    the position. Section III-B leaves the reference to the user; this is the code's choice.
    """
    vx, vy, _ = cmd
    if p_des is None or elapsed is None:
        p = position[:2].copy()
    else:
        p = p_des + (rot_z(yaw) @ np.array([vx, vy, 0.0]))[:2] * elapsed
    if support_centre is not None:
        p = support_centre
    return position[:2] + np.clip(p - position[:2], -max_lead, max_lead)


def desired_yaw(yaw_des: float | None, yaw: float, wz: float, elapsed: float, max_lead: float) -> float:
    """rad, the heading the reference starts from: the previous one advanced by the yaw-rate command wz
    (rad/s) over `elapsed` s (the yaw itself on the first call), clamped to `max_lead` rad of the yaw (the
    difference wrapped to [-pi, pi))."""
    heading = yaw if yaw_des is None else yaw_des + wz * elapsed
    lead = (heading - yaw + np.pi) % (2 * np.pi) - np.pi
    return yaw + float(np.clip(lead, -max_lead, max_lead))


def reference_trajectory(p_des: FloatArray, yaw_des: float, cmd: FloatArray, roll_pitch: FloatArray,
                         z_ref: float, dt: float, k: int) -> tuple[FloatArray, FloatArray]:
    """The reference x_ref of the MPC cost (eq. (13)) over steps i = 1..k, and its yaws (k,) rad.

    yaw_i = yaw_des + wz i dt; v_i = R_z(yaw_i) [vx, vy, 0] (m/s, world); p_i = p_des + sum_{j<=i} v_j dt
    (x, y m); z_i = z_ref (m, ground + height); roll, pitch = roll_pitch (2,) rad; omega_i = [0, 0, wz];
    gravity state 9.81 m/s^2. cmd (3,) [vx, vy m/s in the yaw frame, wz rad/s]; p_des (2,) m; dt s.
    Returns x_ref (k, 13) in the MPC state order [Theta, p, omega, v, g] and yaws (k,).
    """
    vx, vy, wz = cmd
    yaws = yaw_des + wz * dt * np.arange(1, k + 1)
    x_ref = np.zeros((k, 13))
    pos = p_des
    for i in range(k):
        v_world = rot_z(yaws[i]) @ np.array([vx, vy, 0.0])
        pos = pos + v_world[:2] * dt
        x_ref[i, 0:3] = (roll_pitch[0], roll_pitch[1], yaws[i])
        x_ref[i, 3:5] = pos
        x_ref[i, 5] = z_ref
        x_ref[i, 8] = wz
        x_ref[i, 9:11] = v_world[:2]
        x_ref[i, 12] = 9.81
    return x_ref, yaws


def touchdown_targets(t: float, swing_start: FloatArray, swing_dur: FloatArray, feet: FloatArray,
                      foot_yaw: FloatArray, position: FloatArray, velocity: FloatArray, yaw: float,
                      cmd: FloatArray, nominal_hip: FloatArray, shift: FloatArray, stance_time: FloatArray,
                      ground_z: float, cfg: FootPlacementConfig, height: float = 0.5
                      ) -> tuple[FloatArray, FloatArray]:
    """Touch-down targets (2, 3) m and yaws (2,) rad of the current or next swing of each foot (eq. (29)).

    For a foot with a swing (swing_dur (2,) s > 0, starting at swing_start (2,) s), with lead = the time
    until its touch-down (>= 0 s): the hip at touch-down is the CoM `position` (3,) moved by the horizontal
    `velocity` (3,) m/s over the lead, plus the trunk-fixed hip offset `nominal_hip` (2, 3) (moved
    `cfg.lateral_inset` m toward the centre line, plus `shift` (2,) m, the placement integral) rotated by the
    yaw at touch-down, yaw + wz lead; the target is `foot_placement` from it: eq. (29), p_hip + v T_stance/2,
    plus k_v (v - v_cmd) and the centrifugal term of the yaw-rate command (CoM `height` m above the feet), at
    `ground_z` (blind). stance_time (2,) s; cmd (3,) [vx, vy, wz]. A foot without
    a swing keeps its position `feet` (2, 3) and yaw `foot_yaw` (2,).
    """
    vx, vy, wz = cmd
    touchdown = feet.copy()
    td_yaw = foot_yaw.copy()
    for i in range(len(feet)):
        if swing_dur[i] <= 0:
            continue
        lead = max(swing_start[i] + swing_dur[i] - t, 0.0)
        yaw_td = yaw + wz * lead
        hip_rel = nominal_hip[i].copy()  # trunk-fixed hip offset in the yaw frame (no roll feedback)
        hip_rel[1] -= np.sign(hip_rel[1]) * cfg.lateral_inset
        v_xy = np.array([velocity[0], velocity[1], 0.0])
        hip_td = position + v_xy * lead + rot_z(yaw_td) @ (hip_rel + np.array([*shift, 0.0]))
        touchdown[i] = foot_placement(hip_td, velocity, rot_z(yaw_td) @ np.array([vx, vy, 0.0]),
                                      float(stance_time[i]), ground_z, cfg, float(wz), height)
        td_yaw[i] = yaw_td
    if cfg.capture_gain > 0 or cfg.min_width > 0:
        touchdown = capture_adjusted(t, swing_start, swing_dur, feet, touchdown, position, velocity, yaw,
                                     nominal_hip, stance_time, cfg, height)
    return touchdown, td_yaw


def capture_adjusted(t: float, swing_start: FloatArray, swing_dur: FloatArray, feet: FloatArray,
                     touchdown: FloatArray, position: FloatArray, velocity: FloatArray, yaw: float,
                     nominal_hip: FloatArray, stance_time: FloatArray, cfg: FootPlacementConfig,
                     height: float) -> FloatArray:
    """The touch-down targets (2, 3) m with the lateral capture-point correction and the crossing limit
    (biped_gait.capture) applied to each foot that swings now while the other one stands; the others as
    given. Lateral is the yaw frame's y axis (`yaw` rad); the other arguments as in `touchdown_targets`."""
    out = touchdown.copy()
    swinging = (swing_dur > 0) & (swing_start <= t + 1e-9) & (t < swing_start + swing_dur - 1e-9)
    lateral = rot_z(yaw)[:2, 1]  # world x, y of the yaw frame's y axis
    for i in range(len(feet)):
        j = 1 - i
        if not swinging[i] or swinging[j]:
            continue
        inside = -float(np.sign(nominal_hip[i][1]))  # +1: the right foot, whose inside is +y
        width = abs(nominal_hip[i][1] - nominal_hip[j][1]) - 2 * cfg.lateral_inset
        stance_y = float(lateral @ feet[j, :2])
        raibert_y = float(lateral @ touchdown[i, :2])
        y = raibert_y
        if cfg.capture_gain > 0:
            lead = float(swing_start[i] + swing_dur[i] - t)
            target = capture_target(stance_y, float(lateral @ position[:2]), float(lateral @ velocity[:2]),
                                    lead, inside, width, float(stance_time[i]), height)
            y += capture_correction(raibert_y, target, cfg.capture_gain, cfg.capture_deadband)
        if cfg.min_width > 0:
            y = crossing_limit(y, stance_y, inside, cfg.min_width) if cfg.capture_gain == 0 else \
                correction_crossing_limit(y, raibert_y, stance_y, inside, cfg.min_width)
        out[i, :2] += (y - raibert_y) * lateral
    return out


def horizon_feet(t: float, dt: float, position: FloatArray, x_ref: FloatArray, feet: FloatArray,
                 foot_yaw: FloatArray, touchdown: FloatArray, td_yaw: FloatArray, swing_start: FloatArray,
                 swing_dur: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The feet over the horizon, for the B[i] of eq. (12): r_feet (k, 2, 3) m, foot minus CoM, and foot yaws
    (k, 2) rad at t_i = t + i dt (s), i = 0..k-1.

    A foot stays where it is (`feet` (2, 3), `foot_yaw` (2,)) until the touch-down of its current or next
    swing (swing_start + swing_dur, (2,) s, if after t), then is at its target (`touchdown` (2, 3), `td_yaw`
    (2,)). The CoM is the current `position` (3,) at step 0 and the reference x_ref (k, 13) of the step
    before at the others: "B[i] from the desired foot locations, the first step from the current state"
    (text after eq. (12)).
    """
    k = len(x_ref)
    r_feet = np.zeros((k, 2, 3))
    yaws = np.zeros((k, 2))
    for i in range(k):
        ti = t + i * dt
        p_c = position if i == 0 else np.array([*x_ref[i - 1, 3:5], x_ref[i - 1, 5]])
        for f in range(2):
            landed = swing_dur[f] > 0 and ti >= swing_start[f] + swing_dur[f] - 1e-9 and \
                swing_start[f] + swing_dur[f] > t
            foot = touchdown[f] if landed else feet[f]
            r_feet[i, f] = foot - p_c
            yaws[i, f] = td_yaw[f] if landed else foot_yaw[f]
    return r_feet, yaws


class LocomotionPlanner:
    """Gait scheduler, reference and MPC, as run by the MPC node every MPC period."""

    def __init__(self, cfg: PlannerConfig, kinematics: BipedKinematics) -> None:
        self.cfg = cfg
        self.kin = kinematics
        self.mpc = ConvexMpc(cfg.mpc)
        self.gait = GaitScheduler(make_pattern(cfg.gait, cfg.cycle_time), 0.0)
        self.ground_z = 0.0
        upright = kinematics.update(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(10))
        self.nominal_hip = np.array([[0.0, upright[leg].hip_pos[1], 0.0] for leg in LEGS])  # (2, 3) m
        self.placement_int = np.zeros(2)  # m, foot-placement shift in the yaw frame (x, y)
        self.attitude_int = np.zeros(2)  # rad, reference shift of roll, pitch
        self.p_des: FloatArray | None = None
        self.yaw_des: float | None = None  # rad, heading integrated from the yaw-rate command
        self._last_t: float | None = None
        self.last_problem: MpcProblem | None = None  # the QP data of the latest update (benchmark recording)
        self.last_result: MpcResult | None = None
        self.leg_cols = [kinematics.leg_columns(leg) for leg in LEGS]
        self.liftoff = np.zeros((2, 3))  # m, each foot's position last seen in stance (its swing's start)

    def request_gait(self, name: str, t: float) -> None:
        self.gait.request(name, t)

    def update(self, t: float, est: BodyEstimate, cmd: FloatArray, posture: FloatArray) -> Plan:
        """One MPC update at sim time t (s). cmd (3,) [vx, vy, wz]; posture (2,) [roll, pitch] rad."""
        cfg, k, dt = self.cfg, self.cfg.mpc.horizon, self.cfg.mpc.dt
        phase = self.gait.phase(t)
        contact = self.gait.horizon_contacts(t, dt, k)
        rpy = rot_to_rpy(est.rotation)
        yaw = rpy[2]
        legs = self.kin.update(est.position, est.quat, est.q, est.linear_velocity, est.angular_velocity,
                               est.dq)
        feet = np.array([legs[leg].foot_pos for leg in LEGS])
        foot_yaw_now = np.array([yaw_of(legs[leg].foot_rot) for leg in LEGS])
        stance_now = contact[0]
        if stance_now.any():
            self.ground_z = float(feet[stance_now, 2].mean())
        elapsed = None if self._last_t is None else t - self._last_t
        dt_since = 0.0 if elapsed is None else elapsed
        self._last_t = t
        self.attitude_int = clamped_integral(self.attitude_int, cfg.attitude_ki, posture - rpy[:2], dt_since,
                                             cfg.attitude_int_limit)
        v_yaw = rot_z(yaw).T @ est.linear_velocity
        self.placement_int = clamped_integral(self.placement_int, cfg.placement_ki,
                                              v_yaw[:2] - np.array([cmd[0], cmd[1]]), dt_since,
                                              cfg.placement_int_limit)
        standing = contact.all()  # no swing over the horizon: hold the CoM over the centre of support
        self.p_des = desired_position(self.p_des, est.position, yaw, cmd, elapsed,
                                      feet[:, :2].mean(axis=0) if standing else None, cfg.max_position_lead)
        self.yaw_des = desired_yaw(self.yaw_des, yaw, cmd[2], dt_since, cfg.max_yaw_lead)
        x_ref, yaws = reference_trajectory(self.p_des, self.yaw_des, cmd, posture + self.attitude_int,
                                           self.ground_z + cfg.height, dt, k)
        x0 = np.concatenate([rpy, est.position, est.angular_velocity, est.linear_velocity, [9.81]])
        stance_time = self.gait.pattern.stance_time
        swings = [self.gait.swing_info(t, i) for i in range(len(LEGS))]
        swing_start = np.array([s.start for s in swings])
        swing_dur = np.array([s.duration for s in swings])
        # the integral shift keeps walking at speed; the last steps before a stand land under the hips, so the
        # CoM stands over the middle of the feet (with the shift it could end behind the heels)
        shift = np.zeros(2) if self.gait.pending_gait == "stand" else self.placement_int
        touchdown, td_yaw = touchdown_targets(t, swing_start, swing_dur, feet, foot_yaw_now, est.position,
                                              est.linear_velocity, yaw, cmd, self.nominal_hip, shift,
                                              stance_time, self.ground_z, cfg.placement, cfg.height)
        r_feet, foot_yaw = horizon_feet(t, dt, est.position, x_ref, feet, foot_yaw_now, touchdown, td_yaw,
                                        swing_start, swing_dur)
        jac = np.array([legs[leg].jacobian for leg in LEGS]) if cfg.mpc.torque_constraint else None
        self.liftoff[stance_now] = feet[stance_now]
        disturbance = self._leg_momentum_disturbance(t, legs, x_ref, touchdown, swing_start, swing_dur,
                                                     float(np.mean(yaws))) if cfg.leg_momentum else None
        fraction = None if cfg.fractional_contact == "off" else \
            contact_fractions(self.gait.stance_fractions(t, dt, k), cfg.fractional_contact == "double")
        prob = MpcProblem(x0, x_ref, contact, r_feet, foot_yaw, jac, float(np.mean(yaws)), disturbance,
                          fraction)
        result = self.mpc.solve(prob)
        self.last_problem, self.last_result = prob, result
        return Plan(tick=int(round(t * 1000)), wrenches=result.wrenches, mpc_contact=contact[0].copy(),
                    valid=result.success, gait=self.gait.pattern.name, phase=phase, swing_start=swing_start,
                    swing_duration=swing_dur, touchdown=touchdown, touchdown_yaw=td_yaw,
                    apex_height=cfg.swing.apex_height, horizon_contact=contact, cycle_time=cfg.cycle_time,
                    foot_yaw=foot_yaw_now)

    def _leg_momentum_disturbance(self, t: float, legs: dict[str, LegState], x_ref: FloatArray,
                                  touchdown: FloatArray, swing_start: FloatArray, swing_dur: FloatArray,
                                  yaw_avg: float = 0.0) -> FloatArray:
        """(k, 13) known increments of the MPC state: the trunk's angular-velocity change over each step
        caused by the legs' planned motion (biped_mpc.leg_momentum). A swing is the current or next one of
        the leg (liftoff -> touchdown target); the following one (within the horizon) is assumed to repeat
        it one stride ahead. `legs` is this update's kinematics (self.kin at the estimate). Flight steps
        (`flight_inertia`) use the trunk's inertia with the feet on their paths (biped_mpc.leg_momentum).
        With `leg_momentum_substeps` n > 0 the legs' momentum is also sampled n times within each step and
        the attitude change it causes inside a flight step is added (leg_momentum.attitude_increments;
        yaw_avg rad the MPC's average yaw)."""
        cfg, k, dt = self.cfg, self.cfg.mpc.horizon, self.cfg.mpc.dt
        n_sub = cfg.leg_momentum_substeps
        per = max(n_sub, 1)  # samples per step
        # the feet's planned positions and velocities at the step boundaries (and within the steps), then
        # all relative velocities in one elementwise pass (the same operations per sample as one np.cross
        # each)
        times = [t + i * dt for i in range(k + 1)] if n_sub == 0 else \
            [t + j * dt / per for j in range(k * per + 1)]
        feet_p, feet_v = self._planned_feet(times, legs, touchdown, swing_start, swing_dur)
        ref_index = np.maximum(np.arange(len(times)) // per - 1, 0)
        refs = x_ref[ref_index]  # (samples, 13): the reference of the step before
        p_c, v_c, w_c = (refs[:, None, sl] for sl in (slice(3, 6), slice(9, 12), slice(6, 9)))
        ag, inertia_c = self.kin.centroidal_legs()
        jacs = np.array([legs[leg].jacobian for leg in LEGS])
        rel = feet_v - (v_c + np.cross(w_c, feet_p - p_c))
        h_all = leg_angular_momentum(ag, jacs, self.leg_cols, rel)
        d = np.zeros((k, 13))
        d[:, 6:9] = omega_increments(h_all[::per], inertia_c)
        flight = np.zeros(k, bool)
        if cfg.flight_inertia:
            airborne = np.logical_not(self.gait.horizon_contacts(t, dt, k + 1).any(axis=1))
            flight = airborne[:-1] | airborne[1:]  # a step with no stance foot at its start or its end
        inertia_f = inertia_c
        h_world = h_all
        if flight.any():
            h_world = leg_angular_momentum(ag, jacs, self.leg_cols, feet_v - v_c)
            inertia_f = flight_inertia(ag, jacs, self.leg_cols, feet_p[0] - refs[0, 3:6], inertia_c)
            d[flight, 6:9] = omega_increments(h_world[::per], inertia_f)[flight]
        if n_sub > 0 and flight.any():
            inv = np.broadcast_to(np.linalg.inv(inertia_f), (k, 3, 3))
            d[flight, 0:3] = attitude_increments(h_world, inv, n_sub, dt, rot_z(yaw_avg))[flight]
        return d

    def _planned_feet(self, times: list[float], legs: dict[str, LegState], touchdown: FloatArray,
                      swing_start: FloatArray, swing_dur: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The feet's planned positions and velocities (len(times), 2, 3) (m, m/s world) at the sim times
        `times` (s): a stance foot where it is, a swing foot on its swing curve (the next swing one stride
        further on)."""
        swing_cfg = swing_config_for_gait(self.cfg.swing, self.gait.pattern.name)
        cycle = self.gait.pattern.cycle_time
        t_arr = np.asarray(times, float)
        feet_p = np.empty((len(times), 2, 3))
        feet_v = np.zeros((len(times), 2, 3))
        for f, leg in enumerate(LEGS):  # all samples of a foot at once (swing_samples)
            feet_p[:, f] = legs[leg].foot_pos
            dur = float(swing_dur[f])
            if dur <= 0:
                continue
            nxt = t_arr >= swing_start[f] + cycle  # the next swing: one stride further on
            stride = touchdown[f] - self.liftoff[f]
            p0 = np.where(nxt[:, None], touchdown[f], self.liftoff[f])
            p1 = np.where(nxt[:, None], touchdown[f] + stride, touchdown[f])
            s0 = np.where(nxt, swing_start[f] + cycle, swing_start[f])
            during = (s0 <= t_arr) & (t_arr < s0 + dur)
            after = t_arr >= s0 + dur
            feet_p[after, f] = p1[after]
            if during.any():
                feet_p[during, f], feet_v[during, f] = swing_samples(p0[during], p1[during],
                                                                     (t_arr[during] - s0[during]) / dur, dur,
                                                                     swing_cfg)
        return feet_p, feet_v
