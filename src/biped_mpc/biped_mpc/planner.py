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
from biped_core.config import nested, param
from biped_gait.gait import GAITS, GaitScheduler, make_pattern
from biped_gait.swing import (
    FootPlacementConfig,
    SwingConfig,
    foot_placement,
    swing_config_for_gait,
    swing_trajectory,
)

from biped_mpc.dynamics import rot_z
from biped_mpc.kinematics import LEGS, BipedKinematics
from biped_mpc.leg_momentum import leg_angular_momentum, omega_increments
from biped_mpc.mpc import ConvexMpc, MpcConfig, MpcProblem, MpcResult
from biped_mpc.state import BodyEstimate, Plan, rot_to_rpy, yaw_of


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
    # walking fast needs a large clamp: the shift grows with speed (scripts/pitch_integral_vs_speed.py)
    attitude_int_limit: float = param(0.2, "rad", "clamp of the roll/pitch integral's reference shift")
    max_yaw_lead: float = param(0.3, "rad", "clamp of the yaw reference around the estimate")
    # each step loses some momentum (swing-leg impact, the legs' mass the model ignores), which a
    # proportional placement gain alone leaves as a speed deficit
    placement_ki: float = param(0.1, "m/(m/s s)", "integral of the velocity error in the foot placement")
    placement_int_limit: float = param(0.08, "m", "clamp of that integral's placement shift")
    leg_momentum: bool = param(True, "", "give the MPC the trunk rotation the planned leg motion causes "
                               "(biped_mpc/leg_momentum.py)")

    def __post_init__(self) -> None:
        make_pattern(self.gait, self.cycle_time)
        if not 0.3 <= self.height <= 0.6:
            raise ValueError(f"height must be in [0.3, 0.6] m, got {self.height}")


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
        self.p_des: np.ndarray | None = None
        self.yaw_des: float | None = None  # rad, heading integrated from the yaw-rate command
        self._last_t: float | None = None
        self.last_result: MpcResult | None = None
        self.leg_cols = [kinematics.leg_columns(leg) for leg in LEGS]
        self.liftoff = np.zeros((2, 3))  # m, each foot's position last seen in stance (its swing's start)

    def request_gait(self, name: str, t: float) -> None:
        self.gait.request(name, t)

    def update(self, t: float, est: BodyEstimate, cmd: np.ndarray, posture: np.ndarray) -> Plan:
        """One MPC update at sim time t (s). cmd (3,) [vx, vy, wz]; posture (2,) [roll, pitch] rad."""
        cfg, k, dt = self.cfg, self.cfg.mpc.horizon, self.cfg.mpc.dt
        phase = self.gait.phase(t)
        contact = self.gait.horizon_contacts(t, dt, k)
        rot = est.rotation
        rpy = rot_to_rpy(rot)
        yaw = rpy[2]
        legs = self.kin.update(est.position, est.quat, est.q, est.linear_velocity, est.angular_velocity,
                               est.dq)
        feet = np.array([legs[leg].foot_pos for leg in LEGS])
        foot_yaw_now = np.array([yaw_of(legs[leg].foot_rot) for leg in LEGS])
        stance_now = contact[0]
        if stance_now.any():
            self.ground_z = float(feet[stance_now, 2].mean())
        # reference trajectory
        vx, vy, wz = cmd
        x_ref = np.zeros((k, 13))
        # desired position integrated from the command (so the mean velocity tracks it), clamped near p
        if self.p_des is None or self._last_t is None:
            self.p_des = est.position[:2].copy()
        else:
            self.p_des = self.p_des + (rot_z(yaw) @ np.array([vx, vy, 0.0]))[:2] * (t - self._last_t)
        dt_since = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        self.attitude_int = np.clip(self.attitude_int + cfg.attitude_ki * (posture - rpy[:2]) * dt_since,
                                    -cfg.attitude_int_limit, cfg.attitude_int_limit)
        v_yaw = rot_z(yaw).T @ est.linear_velocity
        self.placement_int = np.clip(self.placement_int + cfg.placement_ki * (v_yaw[:2] - np.array([vx, vy]))
                                     * dt_since, -cfg.placement_int_limit, cfg.placement_int_limit)
        if contact.all():  # standing (no swing over the horizon): hold the CoM over the centre of support
            self.p_des = feet[:, :2].mean(axis=0)  # the integrated command may lie outside the feet
        self.p_des = est.position[:2] + np.clip(self.p_des - est.position[:2], -cfg.max_position_lead,
                                                cfg.max_position_lead)
        pos = np.array([*self.p_des, est.position[2]])
        self.yaw_des = yaw if self.yaw_des is None else self.yaw_des + wz * dt_since
        lead = (self.yaw_des - yaw + np.pi) % (2 * np.pi) - np.pi
        self.yaw_des = yaw + float(np.clip(lead, -cfg.max_yaw_lead, cfg.max_yaw_lead))
        yaws = self.yaw_des + wz * dt * np.arange(1, k + 1)
        for i in range(k):
            v_world = rot_z(yaws[i]) @ np.array([vx, vy, 0.0])
            pos = pos + v_world * dt
            x_ref[i, 0:3] = (posture[0] + self.attitude_int[0], posture[1] + self.attitude_int[1], yaws[i])
            x_ref[i, 3:5] = pos[:2]
            x_ref[i, 5] = self.ground_z + cfg.height
            x_ref[i, 8] = wz
            x_ref[i, 9:11] = v_world[:2]
            x_ref[i, 12] = 9.81
        x0 = np.concatenate([rpy, est.position, est.angular_velocity, est.linear_velocity, [9.81]])
        # swing timing and touch-down targets
        swing_start = np.zeros(2)
        swing_dur = np.zeros(2)
        touchdown = feet.copy()
        td_yaw = foot_yaw_now.copy()
        stance_time = self.gait.pattern.stance_time
        for i in range(len(LEGS)):
            info = self.gait.swing_info(t, i)
            swing_start[i], swing_dur[i] = info.start, info.duration
            if info.duration <= 0:
                continue
            t_td = info.start + info.duration
            lead = max(t_td - t, 0.0)
            yaw_td = yaw + wz * lead
            hip_rel = self.nominal_hip[i].copy()  # trunk-fixed hip offset in the yaw frame (no roll feedback)
            hip_rel[1] -= np.sign(hip_rel[1]) * cfg.placement.lateral_inset
            v_xy = np.array([est.linear_velocity[0], est.linear_velocity[1], 0.0])
            # the integral shift keeps walking at speed; the last steps before a stand land under the hips,
            # so the CoM stands over the middle of the feet (with the shift it could end behind the heels)
            stopping = self.gait.pending_gait == "stand"
            shift = np.zeros(3) if stopping else np.array([*self.placement_int, 0.0])
            hip_td = est.position + v_xy * lead + rot_z(yaw_td) @ (hip_rel + shift)
            v_est = est.linear_velocity
            touchdown[i] = foot_placement(hip_td, v_est, rot_z(yaw_td) @ np.array([vx, vy, 0.0]),
                                          float(stance_time[i]), self.ground_z, cfg.placement)
            td_yaw[i] = yaw_td
        # foot positions over the horizon: stay where they are until the next touch-down, then the target
        r_feet = np.zeros((k, 2, 3))
        foot_yaw = np.zeros((k, 2))
        for i in range(k):
            ti = t + i * dt
            p_c = est.position if i == 0 else np.array([*x_ref[i - 1, 3:5], x_ref[i - 1, 5]])
            for f in range(2):
                landed = swing_dur[f] > 0 and ti >= swing_start[f] + swing_dur[f] - 1e-9 and \
                    swing_start[f] + swing_dur[f] > t
                foot = touchdown[f] if landed else feet[f]
                r_feet[i, f] = foot - p_c
                foot_yaw[i, f] = td_yaw[f] if landed else foot_yaw_now[f]
        jac = np.array([legs[leg].jacobian for leg in LEGS]) if cfg.mpc.torque_constraint else None
        for f in range(2):
            if stance_now[f]:
                self.liftoff[f] = feet[f]
        disturbance = self._leg_momentum_disturbance(t, legs, x_ref, touchdown, swing_start, swing_dur) \
            if cfg.leg_momentum else None
        prob = MpcProblem(x0, x_ref, contact, r_feet, foot_yaw, jac, float(np.mean(yaws)), disturbance)
        result = self.mpc.solve(prob)
        self.last_result = result
        return Plan(tick=int(round(t * 1000)), wrenches=result.wrenches, mpc_contact=contact[0].copy(),
                    valid=result.success, gait=self.gait.pattern.name, phase=phase, swing_start=swing_start,
                    swing_duration=swing_dur, touchdown=touchdown, touchdown_yaw=td_yaw,
                    apex_height=cfg.swing.apex_height, horizon_contact=contact, cycle_time=cfg.cycle_time,
                    foot_yaw=foot_yaw_now)

    def _leg_momentum_disturbance(self, t: float, legs: dict, x_ref: np.ndarray, touchdown: np.ndarray,
                                  swing_start: np.ndarray, swing_dur: np.ndarray) -> np.ndarray:
        """(k, 13) known increments of the MPC state: the trunk's angular-velocity change over each step
        caused by the legs' planned motion (biped_mpc.leg_momentum). A swing is the current or next one of
        the leg (liftoff -> touchdown target); the following one (within the horizon) is assumed to repeat
        it one stride ahead. `legs` is this update's kinematics (self.kin at the estimate)."""
        cfg, k, dt = self.cfg, self.cfg.mpc.horizon, self.cfg.mpc.dt
        swing_cfg = swing_config_for_gait(cfg.swing, self.gait.pattern.name)
        cycle = self.gait.pattern.cycle_time
        rel = np.zeros((k + 1, 2, 3))
        for i in range(k + 1):
            ti = t + i * dt
            ref = x_ref[max(i - 1, 0)]
            p_c, v_c, w_c = ref[3:6], ref[9:12], ref[6:9]
            for f, leg in enumerate(LEGS):
                p_foot, v_foot = legs[leg].foot_pos, np.zeros(3)
                if swing_dur[f] > 0:
                    p0, p1, s0 = self.liftoff[f], touchdown[f], swing_start[f]
                    if ti >= s0 + cycle:  # the next swing: one stride further on
                        stride = touchdown[f] - self.liftoff[f]
                        p0, p1, s0 = touchdown[f], touchdown[f] + stride, s0 + cycle
                    if s0 <= ti < s0 + swing_dur[f]:
                        p_foot, v_foot = swing_trajectory(p0, p1, (ti - s0) / swing_dur[f],
                                                          float(swing_dur[f]), swing_cfg)
                    elif ti >= s0 + swing_dur[f]:
                        p_foot = p1
                rel[i, f] = v_foot - (v_c + np.cross(w_c, p_foot - p_c))
        ag, inertia_c = self.kin.centroidal_legs()
        jacs = np.array([legs[leg].jacobian for leg in LEGS])
        h = leg_angular_momentum(ag, jacs, self.leg_cols, rel)
        d = np.zeros((k, 13))
        d[:, 6:9] = omega_increments(h, inertia_c)
        return d
