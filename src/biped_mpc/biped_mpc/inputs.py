"""Checks of the controller nodes' inputs, message by message, on plain values (numpy only; no rclpy).

The ROS adapters (biped_mpc.ros_io) read a message's fields and call the check of its kind here; each
returns the core's data (BodyEstimate, the halves of a Plan, sensor arrays) or a biped_core.validate.Refusal.
The bounds are `InputBounds`, derived from the robot model (robot_constants(): mass, torque and speed
limits): far beyond anything a valid run produces (a refusal of the graph's own data would stall the
lockstep until a timeout), and far below what breaks the cores (1e300, NaN).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from biped_core.validate import (
    Refusal,
    bools,
    first_refusal,
    names_in_order,
    ok,
    quaternion,
    scalar,
    text,
    tick,
    vector,
)
from biped_gait.gait import GAITS
from biped_sim.robot_model import robot_constants

from biped_mpc.state import BodyEstimate, Plan

GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True)
class InputBounds:
    """Largest plausible magnitudes of the inputs (element-wise |x|), and the tick window.

    position_m: m, world positions (trunk, touch-downs); linear_velocity_mps: m/s; angular_velocity_radps:
    rad/s; joint_position_rad: rad; joint_velocity_radps: rad/s (50x the MJCF speed limit);
    joint_effort_nm: N m (10x the MJCF torque limit); accel_mps2: m/s^2 (IMU specific force, impacts
    included); quat_tol: largest | |q| - 1 |; force_n: N per foot (20 robot weights); moment_nm: N m per
    foot; yaw_rad: rad (foot yaws are not wrapped); time_s: s (swing start and durations, cycle time);
    height_m: m (swing apex); max_tick_lead: ticks a message may lead the node's latest tick;
    max_text: characters of a string field; max_horizon: MPC horizon steps of a /gait_state.
    """

    position_m: float = 1.0e4
    linear_velocity_mps: float = 100.0
    angular_velocity_radps: float = 1.0e3
    joint_position_rad: float = 100.0
    joint_velocity_radps: float = 50.0 * robot_constants().speed_limit
    joint_effort_nm: float = 10.0 * robot_constants().torque_limit
    accel_mps2: float = 1.0e5
    quat_tol: float = 0.01
    force_n: float = 20.0 * robot_constants().mass * GRAVITY
    moment_nm: float = 20.0 * robot_constants().mass * GRAVITY
    yaw_rad: float = 1.0e4
    time_s: float = 1.0e7
    height_m: float = 10.0
    max_tick_lead: int = 1000
    max_text: int = 64
    max_horizon: int = 1000

    def __post_init__(self) -> None:
        for k, v in vars(self).items():
            if not v > 0:
                raise ValueError(f"InputBounds.{k} = {v!r} must be > 0")


BOUNDS = InputBounds()
ESTIMATE_SOURCES = ("kf", "ground_truth")


def check_estimate(msg_tick: Any, position: Any, quat: Any, linear_velocity: Any, angular_velocity: Any,
                   names: Sequence[Any], q: Any, dq: Any, foot_contact: Any, source: Any,
                   model_names: Sequence[str], b: InputBounds = BOUNDS,
                   latest: int = -1, foot_switch: Any = ()) -> BodyEstimate | Refusal:
    """A /state_estimate (biped_msgs/BipedState) as a BodyEstimate: tick within `max_tick_lead` of
    `latest`, position (3,) m, quaternion (4,) w x y z of norm 1, velocities (3,), joint names the model's
    in its order, q and dq (n_joints,), foot_contact (2,), source "kf" | "ground_truth", foot_switch (2,)
    or empty (no switches: None in the estimate)."""
    n = len(model_names)
    checks = (tick(msg_tick, "tick", latest, b.max_tick_lead),
              names_in_order(names, model_names, "name"),
              vector(position, 3, b.position_m, "position"),
              quaternion(quat, b.quat_tol, "orientation"),
              vector(linear_velocity, 3, b.linear_velocity_mps, "linear_velocity"),
              vector(angular_velocity, 3, b.angular_velocity_radps, "angular_velocity"),
              vector(q, n, b.joint_position_rad, "position[]"),
              vector(dq, n, b.joint_velocity_radps, "velocity[]"),
              bools(foot_contact, 2, "foot_contact"),
              text(source, b.max_text, "source", ESTIMATE_SOURCES))
    if (r := first_refusal(*checks)) is not None:
        return r
    k, _, p, o, v, w, qq, dqq, fc, src = checks
    switch = None
    if len(foot_switch) != 0:
        checked = bools(foot_switch, 2, "foot_switch")
        if isinstance(checked, Refusal):
            return checked
        switch = ok(checked)
    return BodyEstimate(ok(k), ok(p), ok(o), ok(v), ok(w), ok(qq), ok(dqq), ok(fc), ok(src), switch)


def check_joint_states(names: Sequence[Any], position: Any, velocity: Any, model_names: Sequence[str],
                       b: InputBounds = BOUNDS) -> tuple[np.ndarray, np.ndarray] | Refusal:
    """(q (n,) rad, dq (n,) rad/s) of a /joint_states in the model's joint order."""
    n = len(model_names)
    checks = (names_in_order(names, model_names, "name"),
              vector(position, n, b.joint_position_rad, "position"),
              vector(velocity, n, b.joint_velocity_radps, "velocity"))
    if (r := first_refusal(*checks)) is not None:
        return r
    return ok(checks[1]), ok(checks[2])


def check_imu(quat: Any, gyro: Any, accel: Any,
              b: InputBounds = BOUNDS) -> tuple[np.ndarray, np.ndarray, np.ndarray] | Refusal:
    """(quaternion (4,) w x y z, gyro (3,) rad/s, accelerometer (3,) m/s^2) of an /imu."""
    checks = (quaternion(quat, b.quat_tol, "orientation"),
              vector(gyro, 3, b.angular_velocity_radps, "angular_velocity"),
              vector(accel, 3, b.accel_mps2, "linear_acceleration"))
    if (r := first_refusal(*checks)) is not None:
        return r
    return ok(checks[0]), ok(checks[1]), ok(checks[2])


def check_odometry(position: Any, quat: Any, linear: Any, angular: Any,
                   b: InputBounds = BOUNDS) -> tuple[np.ndarray, ...] | Refusal:
    """(position (3,) m, quaternion (4,), linear velocity (3,) m/s, angular velocity (3,) rad/s) of a
    /ground_truth/odom."""
    checks = (vector(position, 3, b.position_m, "position"), quaternion(quat, b.quat_tol, "orientation"),
              vector(linear, 3, b.linear_velocity_mps, "linear"),
              vector(angular, 3, b.angular_velocity_radps, "angular"))
    if (r := first_refusal(*checks)) is not None:
        return r
    return ok(checks[0]), ok(checks[1]), ok(checks[2]), ok(checks[3])


@dataclass(frozen=True)
class WrenchHalf:
    """The /foot_wrenches half of a Plan: tick, wrenches (2, 6) [F N; M N m] world, mpc_contact (2,) bool,
    valid, foot_yaw (2,) rad."""

    tick: int
    wrenches: np.ndarray
    mpc_contact: np.ndarray
    valid: bool
    foot_yaw: np.ndarray


def check_foot_wrenches(msg_tick: Any, forces: Sequence[Any], moments: Sequence[Any], in_contact: Any,
                        foot_yaw: Any, valid: Any, b: InputBounds = BOUNDS,
                        latest: int = -1) -> WrenchHalf | Refusal:
    """A /foot_wrenches: `forces`, `moments` one (3,) per foot (2 feet), in_contact and foot_yaw (2,)."""
    if len(forces) != 2 or len(moments) != 2:
        return Refusal("length", f"feet: {len(forces)}, expected 2")
    checks = (tick(msg_tick, "tick", latest, b.max_tick_lead),
              *(vector(f, 3, b.force_n, "force") for f in forces),
              *(vector(m, 3, b.moment_nm, "moment") for m in moments),
              bools(in_contact, 2, "in_contact"), vector(foot_yaw, 2, b.yaw_rad, "foot_yaw"))
    if (r := first_refusal(*checks)) is not None:
        return r
    k, f0, f1, m0, m1, contact, yaw = (cast(Any, ok(c)) for c in checks)  # each checked above
    wrenches = np.array([np.concatenate([f0, m0]), np.concatenate([f1, m1])])
    return WrenchHalf(int(k), wrenches, contact, bool(valid), yaw)


@dataclass(frozen=True)
class GaitHalf:
    """The /gait_state half of a Plan (field meanings: biped_mpc.state.Plan)."""

    tick: int
    gait: str
    phase: float
    cycle_time: float
    swing_start: np.ndarray
    swing_duration: np.ndarray
    touchdown: np.ndarray
    touchdown_yaw: np.ndarray
    apex_height: float
    horizon_contact: np.ndarray


def check_gait_state(msg_tick: Any, gait: Any, phase: Any, cycle_time: Any, swing_start: Any,
                     swing_duration: Any, touchdown: Sequence[Any], touchdown_yaw: Any, apex_height: Any,
                     horizon_contact: Any, b: InputBounds = BOUNDS, latest: int = -1) -> GaitHalf | Refusal:
    """A /gait_state: gait one of GAITS, phase, cycle_time > 0 s, swing timing (2,) s (durations >= 0),
    touchdown one (3,) m per foot, touchdown_yaw (2,) rad, apex_height m, horizon_contact row-major
    (horizon, 2) 0/1 with 1 <= horizon <= max_horizon."""
    hc = bools(horizon_contact, len(horizon_contact) if hasattr(horizon_contact, "__len__") else -1,
               "horizon_contact")
    if not isinstance(hc, Refusal) and (hc.size % 2 or not 2 <= hc.size <= 2 * b.max_horizon):
        hc = Refusal("length", f"horizon_contact: {hc.size} elements, expected 2 x horizon")
    if len(touchdown) != 2:
        return Refusal("length", f"touchdown: {len(touchdown)} points, expected 2")
    checks = (tick(msg_tick, "tick", latest, b.max_tick_lead), text(gait, b.max_text, "gait", GAITS),
              scalar(phase, b.time_s, "phase"), scalar(cycle_time, b.time_s, "cycle_time", lo=0.0),
              vector(swing_start, 2, b.time_s, "swing_start"),
              vector(swing_duration, 2, b.time_s, "swing_duration"),
              *(vector(p, 3, b.position_m, "touchdown") for p in touchdown),
              vector(touchdown_yaw, 2, b.yaw_rad, "touchdown_yaw"),
              scalar(apex_height, b.height_m, "apex_height"), hc)
    if (r := first_refusal(*checks)) is not None:
        return r
    k, g, ph, ct, ss, sd, t0, t1, ty, ah, hcc = (cast(Any, ok(c)) for c in checks)  # each checked above
    if np.any(sd < 0):
        return Refusal("magnitude", "swing_duration: negative")
    return GaitHalf(int(k), str(g), float(ph), float(ct), ss, sd, np.array([t0, t1]), ty, float(ah),
                    np.asarray(hcc).reshape(-1, 2))


def plan_of(w: WrenchHalf | None, g: GaitHalf) -> Plan:
    """The Plan of checked halves (the wrench half None: zero wrenches, the estimator needs only the
    timing); its tick is the wrench half's (the gait half's without one)."""
    return Plan(tick=w.tick if w is not None else g.tick,
                wrenches=w.wrenches if w is not None else np.zeros((2, 6)),
                mpc_contact=w.mpc_contact if w is not None else np.zeros(2, bool),
                valid=w.valid if w is not None else False, gait=g.gait, phase=g.phase,
                swing_start=g.swing_start, swing_duration=g.swing_duration, touchdown=g.touchdown,
                touchdown_yaw=g.touchdown_yaw, apex_height=g.apex_height, horizon_contact=g.horizon_contact,
                cycle_time=g.cycle_time, foot_yaw=w.foot_yaw if w is not None else np.zeros(2))


def plan_is_finite(plan: Plan) -> bool:
    """Every float a Plan puts on the wire is finite (what mpc_node checks before publishing one); the
    swing start of a leg that never swings (duration 0: +inf in the gait core) is sent as 0 (ros_io)."""
    start = np.where(np.asarray(plan.swing_duration) > 0, plan.swing_start, 0.0)
    return bool(all(np.all(np.isfinite(np.asarray(a, float))) for a in (
        plan.wrenches, start, plan.swing_duration, plan.touchdown, plan.touchdown_yaw,
        plan.foot_yaw, [plan.phase, plan.cycle_time, plan.apex_height])))
