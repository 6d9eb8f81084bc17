"""Low-level controller (1 kHz): foot wrenches and swing PD mapped to joint torques.

Stance leg i (Li & Nguyen eq. (26)-(27)): tau_i = -J_i^T [F_i; M_i], the minus because the MPC's wrench is
the ground's action on the robot while the leg pushes the ground. J_i (6, 5) from Pinocchio at the current
configuration.
Swing leg (eq. (30)-(31)): F = Kp (p_d - p) + Kd (v_d - v) on the foot point, plus a PD on the foot's pitch
and yaw (the leg's 5 joints are two more than the 3 of a point foot: without it the ankle and hip yaw would
be limp), tau = J_v^T F + J_w^T M, plus the inverse-dynamics feedforward of the swing curve (gain k_ff)
    tau_ff = k_ff M_ll ddq_d + h_l,   ddq_d = J5^+ ([a_d; 0; 0] - dJ5/dt dq)
(M_ll, h_l the leg's mass matrix and Coriolis + gravity torques, a_d (3,) the swing curve's acceleration, J5
the foot's linear rows and its pitch and yaw rows, J5^+ a damped pseudo-inverse), so that the foot keeps up
with a short swing at high speed instead of lagging behind the PD's set point (docs/NOTES.md, lowlevel).
Torques are clamped to +-tau_max and are always finite.
A swing joint faster than `soft_speed_limit` (`flight_soft_speed_limit` while both legs swing) is braked by
`speed_brake` times the excess, which keeps the swing legs under the actuators' 21 rad/s at higher walking
speeds; a stance joint by `stance_speed_brake`
(a foot pivoting on a stair edge, which the MPC's moment would otherwise spin up).
On stairs (blind): the swing PD's horizontal force is capped at `swing_force_limit` (a foot held back by
a riser otherwise pulls the trunk into a trip), and the stumble reflex (biped_gait.swing_reflex) lifts a
swing foot that trails its curve. With the feet's contact switches (BodyEstimate.foot_switch), a foot still
in the air at its scheduled touch-down (a stair lower than the blind target) keeps reaching down, level,
until it touches (`late_extend_speed`), instead of taking a stance wrench that would spin the free foot.
Safe mode (watchdog: stale plan or stale state, or any non-finite input): joint damping tau = -d dq.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from biped_core.arrays import BoolArray, FloatArray, all_finite
from biped_core.config import nested, param
from biped_core.ticks import tick_to_seconds
from biped_gait.swing import FLIGHT_GAITS, SwingConfig, swing_config_for_gait, swing_point
from biped_gait.swing_reflex import SwingReflexConfig, reflex_lift, travel_lag
from biped_sim.robot_model import robot_constants

from biped_mpc.kinematics import LEGS, BipedKinematics, LegState
from biped_mpc.small_linalg import solve
from biped_mpc.state import BodyEstimate, Plan


@dataclass(frozen=True)
class LowLevelConfig:
    """lowlevel_node's controller (eq. (26)-(31))."""

    kp_swing: tuple[float, float, float] = param((1000.0, 1000.0, 1000.0), "N/m",
                                                 "swing foot PD stiffness, world x y z (eq. (30))")
    kd_swing: tuple[float, float, float] = param((25.0, 25.0, 25.0), "N s/m", "swing foot PD damping, x y z")
    # a swing foot blocked by a riser trails its curve by up to 0.2 m: the PD's pull on it (kp x lag), pushed
    # against the riser, comes back through the hip as a trip that pitches the trunk forward
    swing_force_limit: float = param(60.0, "N", "largest horizontal force of the swing foot PD, x y (0: no "
                                     "limit)")
    # blind, but with a foot contact switch (BodyEstimate.foot_switch): at a scheduled touch-down the foot
    # may still be above a lower stair, where the stance wrench would spin it
    late_extend_speed: float = param(1.0, "m/s", "walking: a foot not yet touching at its scheduled "
                                     "touch-down (foot contact switch) keeps reaching down at this speed, "
                                     "level, until it touches (0: the stance wrench at once)")
    late_extend_window: float = param(0.05, "s", "longest such reach after the scheduled touch-down")
    # after a push the foot is late because it is still travelling to a target that moved, not because the
    # ground is lower: reaching down there delays the support the robot needs
    late_extend_max_offset: float = param(0.06, "m", "no late reach for a foot farther than this from its "
                                          "touch-down point horizontally at the scheduled touch-down (0: "
                                          "any)")
    late_extend_max_lateral_speed: float = param(0.3, "m/s", "no late reach while the trunk moves sideways "
                                                 "(across the foot's heading) faster than this at the "
                                                 "scheduled touch-down, i.e. after a push (0: any)")
    # after a push sideways the swing foot's target moves 0.2-0.3 m within its 0.15 s swing: capped at 60 N
    # it lands ~0.1 m short; the riser that the cap is for holds a foot back along its heading
    swing_force_limit_axes: str = param("forward", "", "when swing_force_limit caps: horizontal (always) "
                                        "or forward (only while the force's part along the foot's heading "
                                        "exceeds it: a foot held back by a riser)",
                                        choices=("horizontal", "forward"))
    swing_uncap_lateral_speed: float = param(0.5, "m/s", "with swing_force_limit_axes forward: the cap is "
                                             "lifted only while the trunk moves sideways (across its "
                                             "heading) faster than this (0: always), i.e. after a push")
    kp_foot_rot: float = param(15.0, "N m/rad", "swing foot pitch and yaw stiffness")
    kd_foot_rot: float = param(0.5, "N m s/rad", "swing foot pitch and yaw damping")
    torque_limit: float = robot_constants().torque_limit  # N m, output clamp: the actuators' limit (MJCF)
    safe_damping: float = param(1.0, "N m s/rad", "joint damping of the safe mode")
    soft_speed_limit: float = param(15.0, "rad/s", "a joint faster than this is braked (the actuators' "
                                    "limit is 21 rad/s)")
    speed_brake: float = param(5.0, "N m s/rad", "swing joints: damping on the speed above soft_speed_limit")
    # in a flight (hop, run) the legs' swing is what turns the trunk, and the MPC plans on the swing curves
    # (biped_mpc/leg_momentum.py): braked, the feet lag them and land still moving forward
    flight_soft_speed_limit: float = param(18.0, "rad/s", "soft_speed_limit while both legs swing (a flight)")
    # a foot landing on a stair edge pivots freely, and the ankle torque of the MPC's moment, which the edge
    # cannot resist, spins it up; stance joints under the limit keep exactly -J^T W
    stance_speed_brake: float = param(10.0, "N m s/rad", "stance joints: the same brake")
    max_plan_age: int = param(90, "ticks", "plan age that trips the safe mode (3 MPC periods)")
    swing_feedforward: float = param(1.0, "", "gain k_ff of the swing leg's inverse-dynamics feedforward "
                                     "(0: PD only)")
    feedforward_damping: float = param(0.05, "", "damping of the feedforward's pseudo-inverse J5^+ (near a "
                                       "straight knee)")
    swing: SwingConfig = nested(SwingConfig)
    reflex: SwingReflexConfig = nested(SwingReflexConfig)

    def __post_init__(self) -> None:
        if self.torque_limit <= 0 or self.max_plan_age < 1:
            raise ValueError("torque_limit must be > 0 N m and max_plan_age >= 1 tick")
        if self.swing_force_limit_axes not in ("horizontal", "forward"):
            raise ValueError(f"swing_force_limit_axes: {self.swing_force_limit_axes!r} is not one of "
                             "horizontal|forward")
        if min(self.speed_brake, self.stance_speed_brake) < 0 or self.soft_speed_limit <= 0:
            raise ValueError("speed_brake and stance_speed_brake must be >= 0 N m s/rad, "
                             "soft_speed_limit > 0 rad/s")


def limit_horizontal(force: FloatArray, limit: float) -> FloatArray:
    """force (3,) N with its x, y part scaled down to at most `limit` N in norm (z unchanged)."""
    fx, fy = float(force[0]), float(force[1])
    capped = limit_xy(fx, fy, limit)
    if capped == (fx, fy):
        return force
    out = force.copy()
    out[:2] = capped
    return out


def limit_xy(fx: float, fy: float, limit: float) -> tuple[float, float]:
    """(fx, fy) N scaled down to at most `limit` N in norm, in Python floats (`limit_horizontal`'s x, y)."""
    norm = float(np.hypot(fx, fy))  # (math.hypot rounds differently in the last bit now and then)
    if norm <= limit:
        return fx, fy
    scale = limit / norm
    return fx * scale, fy * scale


def limit_when_held_back(force: FloatArray, limit: float, heading: FloatArray) -> FloatArray:
    """force (3,) N capped as `limit_horizontal` (x, y norm at most `limit` N) only while its part along the
    level unit vector `heading` (3,) exceeds the limit (a foot held back by a riser trails its curve along
    it); otherwise unchanged, so a swing sent sideways gets the PD's full lateral force."""
    if abs(float(force @ heading)) <= limit:
        return force
    return limit_horizontal(force, limit)


def speed_across(cos_yaw: float, sin_yaw: float, vel: FloatArray) -> float:
    """m/s, |vel (3,) world| across a level heading (cos yaw, sin yaw): the trunk's sideways speed relative to
    a foot (foot_heading), how the low level tells a push."""
    return abs(-sin_yaw * float(vel[0]) + cos_yaw * float(vel[1]))


def foot_heading(rot: FloatArray) -> tuple[float, float, float]:
    """(yaw rad, cos yaw, sin yaw) of a foot's x axis, rot (3, 3) its world orientation; [-sin, cos, 0] is its
    level pitch axis. Python floats: the same doubles as numpy's scalars, without their per-call cost."""
    x, y = float(rot[0, 0]), float(rot[1, 0])
    yaw = math.atan2(y, x)
    return yaw, math.cos(yaw), math.sin(yaw)


class LowLevelController:
    """Turns the latest Plan and state estimate into the joint torque command of one tick."""

    MODE_NORMAL, MODE_SAFE = 0, 1

    def __init__(self, cfg: LowLevelConfig, kinematics: BipedKinematics) -> None:
        self.cfg = cfg
        self.kin = kinematics
        self.cols = [kinematics.leg_columns(leg) for leg in LEGS]
        self._slices = [slice(int(c[0]), int(c[-1]) + 1) for c in self.cols]  # (consecutive: kinematics)
        self.liftoff = np.zeros((2, 3))
        self.was_swing = np.zeros(2, bool)
        self.mode = self.MODE_NORMAL
        self.safe_ticks = 0
        self.desired_foot = np.zeros((2, 3))
        self.reflex_latched = np.zeros(2)  # m, each swing's stumble-reflex lift so far (swing_reflex.py)
        self.reach = np.zeros((2, 4))  # per leg: t0 s, x, y, z m of a late foot's reach (t0 NaN: none)
        self.reach[:, 0] = np.nan
        self._kp = np.array(cfg.kp_swing)
        self._kd = np.array(cfg.kd_swing)
        self._kp_floats, self._kd_floats = tuple(map(float, cfg.kp_swing)), tuple(map(float, cfg.kd_swing))
        self._ff_reg = cfg.feedforward_damping ** 2 * np.eye(5)  # lam^2 I of the damped pseudo-inverse
        self._swing_cfg: dict[str, SwingConfig] = {}  # swing_config_for_gait per gait name

    def safe_torques(self, dq: FloatArray) -> FloatArray:
        """(10,) N m of the safe mode: tau = -safe_damping dq for dq (10,) rad/s, non-finite speeds as 0."""
        out = -self.cfg.safe_damping * np.nan_to_num(dq, nan=0.0, posinf=0.0, neginf=0.0)
        return np.clip(out, -self.cfg.torque_limit, self.cfg.torque_limit)

    def step(self, est: BodyEstimate, plan: Plan | None) -> FloatArray:
        """(10,) joint torques (N m) for the state estimate of tick est.tick: a stance leg -J^T [F; M]
        (eq. (26)), a swing leg the Cartesian PD J_v^T F (eq. (30)-(31)) with the foot-orientation PD, the
        feedforward and the speed brake; the safe mode's damping without a fresh, finite plan."""
        cfg = self.cfg
        if plan is None or est.tick - plan.tick > cfg.max_plan_age or not est.is_finite() \
                or not all_finite(plan.wrenches):
            self.mode = self.MODE_SAFE
            self.safe_ticks += 1
            return self.safe_torques(est.dq)
        self.mode = self.MODE_NORMAL
        t = tick_to_seconds(est.tick)
        legs = self.kin.update(est.position, est.quat, est.q, est.linear_velocity, est.angular_velocity,
                               est.dq)
        swinging = plan.in_swing(t)
        # Python bools and floats for the two legs (the same doubles, without numpy's per-call overhead)
        swing_now, phases = swinging.tolist(), plan.swing_phase(t, swinging).tolist()
        soft_limit = cfg.flight_soft_speed_limit if all(swing_now) else cfg.soft_speed_limit
        # the brakes are zero unless some joint is beyond the lower of the two limits (most ticks)
        dq_now = est.dq.tolist()
        braking = max(max(dq_now), -min(dq_now)) > min(soft_limit, cfg.soft_speed_limit)  # max |dq|
        tau = np.zeros(10)
        for i, leg in enumerate(LEGS):
            ls = legs[leg]
            if swing_now[i]:
                if not self.was_swing[i]:
                    self.liftoff[i] = ls.foot_pos
                    self.reflex_latched[i] = 0.0
                swing_cfg = self._swing_config(plan.gait)
                liftoff, touchdown = self.liftoff[i].tolist(), plan.touchdown[i].tolist()
                p_d, v_d, a_d = swing_point(liftoff, touchdown, phases[i], float(plan.swing_duration[i]),
                                            swing_cfg)
                foot, foot_vel = ls.foot_pos.tolist(), ls.foot_vel.tolist()
                if cfg.reflex.gain > 0:
                    descent = (swing_cfg.apex_phase + swing_cfg.apex_hold) * (1.0 - swing_cfg.land_early)
                    lag = travel_lag(liftoff, touchdown, p_d, foot)
                    self.reflex_latched[i], lift = reflex_lift(float(self.reflex_latched[i]), lag,
                                                               phases[i], descent, cfg.reflex)
                    p_d[2] += lift
                self.desired_foot[i] = p_d
                self.reach[i, 1:] = plan.touchdown[i]  # where a late foot will reach down from
                kp, kd = self._kp_floats, self._kd_floats  # kp (p_d - p) + kd (v_d - v), per axis
                fx = kp[0] * (p_d[0] - foot[0]) + kd[0] * (v_d[0] - foot_vel[0])
                fy = kp[1] * (p_d[1] - foot[1]) + kd[1] * (v_d[1] - foot_vel[1])
                fz = kp[2] * (p_d[2] - foot[2]) + kd[2] * (v_d[2] - foot_vel[2])
                yaw, cos_yaw, sin_yaw = foot_heading(ls.foot_rot)
                if cfg.swing_force_limit > 0:
                    sideways = speed_across(cos_yaw, sin_yaw, est.linear_velocity)
                    if cfg.swing_force_limit_axes == "forward" and sideways > cfg.swing_uncap_lateral_speed:
                        fx, fy, fz = limit_when_held_back(np.array([fx, fy, fz]), cfg.swing_force_limit,
                                                          np.array([cos_yaw, sin_yaw, 0.0])).tolist()
                    else:
                        fx, fy = limit_xy(fx, fy, cfg.swing_force_limit)
                lateral = (-sin_yaw, cos_yaw, 0.0)  # the foot's pitch axis, level
                mx, my, mz = self._foot_orientation_moment(ls.foot_rot, ls.foot_omega, plan.touchdown_yaw[i],
                                                           (yaw, lateral))
                jac = ls.jacobian  # J_v^T F + J_w^T M
                tau_leg = jac[:3].T @ np.array([fx, fy, fz]) + jac[3:].T @ np.array([mx, my, mz])
                if cfg.swing_feedforward > 0:
                    tau_leg = tau_leg + self._swing_feedforward(leg, ls, a_d, lateral)
                if braking:
                    tau_leg = tau_leg - self._speed_brake(est.dq[self.cols[i]], cfg.speed_brake, soft_limit)
            elif plan.mpc_contact[i] and self._reaching(i, t, plan.gait, est.foot_switch, ls,
                                                        est.linear_velocity):
                target = self.reach[i, 1:].copy()  # the swing's target, sinking since the touch-down
                target[2] -= cfg.late_extend_speed * (t - self.reach[i, 0])
                force = self._kp * (target - ls.foot_pos) + self._kd * (
                    np.array([0.0, 0.0, -cfg.late_extend_speed]) - ls.foot_vel)
                yaw, cos_yaw, sin_yaw = foot_heading(ls.foot_rot)  # held at its own heading
                moment = self._foot_orientation_moment(ls.foot_rot, ls.foot_omega, yaw,
                                                       (yaw, np.array([-sin_yaw, cos_yaw, 0.0])))
                tau_leg = ls.jacobian[:3].T @ force + ls.jacobian[3:].T @ moment
                if braking:
                    tau_leg = tau_leg - self._speed_brake(est.dq[self.cols[i]], cfg.speed_brake, soft_limit)
                self.desired_foot[i] = target
            elif plan.mpc_contact[i]:
                tau_leg = -ls.jacobian.T @ plan.wrenches[i]
                self.desired_foot[i] = ls.foot_pos
                if braking:
                    tau_leg = tau_leg - self._speed_brake(est.dq[self.cols[i]], cfg.stance_speed_brake)
            else:  # scheduled stance the MPC planned as swing (touch-down between MPC ticks): hold the leg
                tau_leg = -cfg.safe_damping * est.dq[self.cols[i]]
            self.was_swing[i] = swing_now[i]
            tau[self._slices[i]] = tau_leg
        if not all_finite(tau):
            self.mode = self.MODE_SAFE
            return self.safe_torques(est.dq)
        return np.minimum(np.maximum(tau, -cfg.torque_limit), cfg.torque_limit)  # np.clip's operations

    def _swing_config(self, gait: str) -> SwingConfig:
        """swing_config_for_gait(cfg.swing, gait), looked up by name (hashing the config costs more)."""
        found = self._swing_cfg.get(gait)
        if found is None:
            found = self._swing_cfg[gait] = swing_config_for_gait(self.cfg.swing, gait)
        return found

    def _reaching(self, i: int, t: float, gait: str, touch: BoolArray | None, ls: LegState,
                  trunk_vel: FloatArray) -> bool:
        """Whether leg i, scheduled in stance at t (s), is a late foot still reaching down for the ground:
        from its scheduled touch-down until its contact switch (touch (2,) bool; None: no switches) closes
        or late_extend_window has passed; not begun for a foot (ls: its LegState) farther than
        late_extend_max_offset from its touch-down point horizontally, nor while the trunk (trunk_vel (3,)
        m/s, world) moves across the foot's heading faster than late_extend_max_lateral_speed. Not in the
        flight gaits (hop, run), whose feet land from a flight on time or late by design."""
        cfg = self.cfg
        if cfg.late_extend_speed <= 0 or touch is None or gait in FLIGHT_GAITS:
            return False
        if self.was_swing[i]:
            self.reach[i, 0] = t
            if cfg.late_extend_max_offset > 0:
                dx, dy = float(ls.foot_pos[0] - self.reach[i, 1]), float(ls.foot_pos[1] - self.reach[i, 2])
                if dx * dx + dy * dy > cfg.late_extend_max_offset ** 2:
                    self.reach[i, 0] = np.nan
            if cfg.late_extend_max_lateral_speed > 0:
                _, cos_yaw, sin_yaw = foot_heading(ls.foot_rot)
                if speed_across(cos_yaw, sin_yaw, trunk_vel) > cfg.late_extend_max_lateral_speed:
                    self.reach[i, 0] = np.nan
        t0 = self.reach[i, 0]
        if t0 != t0:  # NaN: this stance has settled
            return False
        if touch[i] or t - t0 >= cfg.late_extend_window - 1e-9:
            self.reach[i, 0] = np.nan
            return False
        return True

    def _speed_brake(self, dq_leg: FloatArray, gain: float, limit: float | None = None) -> FloatArray:
        """(5,) N m, the speed governor: gain (N m s/rad) times each joint's speed beyond `limit` (rad/s;
        None: soft_speed_limit), along its motion (zero for joints under the limit), which keeps them under
        the actuators' 21 rad/s."""
        excess = np.maximum(np.abs(dq_leg) - (self.cfg.soft_speed_limit if limit is None else limit), 0.0)
        return gain * np.sign(dq_leg) * excess

    def _swing_feedforward(self, leg: str, ls: LegState, acc: list[float],
                           lateral: tuple[float, float, float]) -> FloatArray:
        """(5,) N m: k_ff M_ll ddq_d + h_l for the foot acceleration acc [x, y, z] m/s^2, foot not rotating;
        lateral the foot's level pitch axis (-sin yaw, cos yaw, 0) (foot_heading)."""
        bias = self.kin.swing_bias(leg)
        b0, b1, b2, _b3, _b4, b5 = bias.tolist()
        jac, lat = ls.jacobian, np.array(lateral)  # (numpy products about `lateral`: the bits of before)
        j5 = np.empty((5, 5))  # the foot's linear rows, its pitch row about `lateral` and its yaw row
        j5[:3] = jac[:3]
        j5[3] = lat @ jac[3:]
        j5[4] = jac[5]
        task = np.array([acc[0] - b0, acc[1] - b1, acc[2] - b2, -float(lat @ bias[3:]), -b5])
        ddq: FloatArray = j5.T @ solve(j5 @ j5.T + self._ff_reg, task)
        k_ff = self.cfg.swing_feedforward
        return self.kin.leg_inverse_dynamics(leg, ddq if k_ff == 1.0 else k_ff * ddq)  # k_ff M ddq + h

    def _foot_orientation_moment(self, rot: FloatArray, omega: FloatArray, yaw_des: float,
                                 yaw_lateral: tuple[float, FloatArray | tuple[float, float, float]]
                                 ) -> list[float]:
        """[x, y, z] N m, the world moment driving the swing foot flat (pitch 0) and to heading yaw_des;
        yaw_lateral the foot's yaw (rad) and level pitch axis (3,) (foot_heading)."""
        pitch = -math.asin(min(max(float(rot[2, 0]), -1.0), 1.0))  # np.clip's operations on a scalar
        yaw, lateral = yaw_lateral
        lx, ly = float(lateral[0]), float(lateral[1])
        yaw_err = (float(yaw_des) - yaw + math.pi) % (2 * math.pi) - math.pi
        wx, wy, wz = omega.tolist()
        w_lat = wx * lx + wy * ly  # the foot's rate about its level pitch axis
        kp, kd = self.cfg.kp_foot_rot, self.cfg.kd_foot_rot
        # kp (-pitch lateral + yaw_err e_z) - kd ((omega . lateral) lateral + omega_z e_z)
        return [kp * (-pitch * lx) - kd * (w_lat * lx), kp * (-pitch * ly) - kd * (w_lat * ly),
                kp * yaw_err - kd * wz]
