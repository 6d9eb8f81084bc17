"""One mapping from node parameters (names, defaults, descriptions, units) to the controller configs.

The nodes call these with a getter that declares the ROS parameter; tests and plain loops call them with a
getter that reads a `config/<node>.yaml` dict. So a plain loop is configured exactly like the graph.
A getter is `get(name, default, description) -> value`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from biped_gait.swing import FootPlacementConfig, SwingConfig

from biped_mpc.estimator import EstimatorConfig
from biped_mpc.lowlevel import LowLevelConfig
from biped_mpc.mpc import MpcConfig
from biped_mpc.planner import PlannerConfig

Getter = Callable[[str, Any, str], Any]
DEFAULT_Q = [100.0, 100.0, 20.0, 50.0, 50.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]


def from_dict(values: dict[str, Any]) -> Getter:
    """A getter over a ros__parameters dict (missing keys take the default)."""
    return lambda name, default, _desc: values.get(name, default)


def swing_config(get: Getter) -> SwingConfig:
    return SwingConfig(apex_height=get("swing_apex_height", 0.08, "m, swing apex above lift-off/touch-down"),
                       apex_phase=get("swing_apex_phase", 0.4, "swing phase of the apex"),
                       apex_hold=get("swing_apex_hold", 0.0, "fraction of the swing held at the apex"))


def planner_config(get: Getter) -> PlannerConfig:
    """mpc_node parameters -> PlannerConfig (checked by the dataclasses)."""
    mpc = MpcConfig(
        horizon=get("horizon", 10, "MPC horizon steps"),
        dt=get("mpc_dt", 0.03, "s, MPC step and update period"),
        model=get("model", 3, "simplified dynamics model 1 | 2 | 3 (Section III-A)"),
        mu=get("mu", 0.5, "friction coefficient of the pyramid"),
        fz_min=get("fz_min", 1.0, "N, least normal force of a stance foot"),
        fz_max=get("fz_max", 250.0, "N, largest normal force of a stance foot"),
        torque_limit=get("torque_limit", 33.5, "N m, joint torque bound inside the QP"),
        torque_constraint=get("torque_constraint", True, "apply eq. (16) |J^T u| <= tau_max"),
        q_weights=tuple(get("q_weights", DEFAULT_Q, "state weights roll pitch yaw x y z wx wy wz vx vy vz")),
        r_weight=get("r_weight", 1e-5, "input weight"),
        inertia=tuple(get("inertia", [0.0443, 0.0535, 0.0214], "kg m^2, body-frame diagonal inertia")),
        solver=get("qp_solver", "daqp", "QP solver: daqp (exact dual active set) | osqp (warm-started ADMM)"),
    )
    return PlannerConfig(
        mpc=mpc,
        placement=FootPlacementConfig(
            velocity_gain=get("placement_velocity_gain", 0.10, "s, Raibert feedback gain"),
            max_offset=get("placement_max_offset", 0.25, "m, foot target clamp around the hip"),
            lateral_inset=get("placement_lateral_inset", 0.03, "m, foot target shift toward the centre")),
        swing=swing_config(get),
        gait=get("gait", "stand", "stand | walk | hop | run"),
        cycle_time=get("cycle_time", 0.30, "s, gait cycle"),
        height=get("height", 0.50, "m, trunk height above the stance feet"),
        placement_ki=get("placement_ki", 0.1, "m/(m/s s), integral of the velocity error in the placement"),
        attitude_ki=get("attitude_ki", 2.0, "1/s, integral action on roll and pitch"),
        attitude_int_limit=get("attitude_int_limit", 0.2, "rad, clamp of the roll/pitch integral's shift"),
        leg_momentum=get("leg_momentum", True, "MPC knows the trunk rotation the planned leg motion causes"),
    )


def lowlevel_config(get: Getter) -> LowLevelConfig:
    """lowlevel_node parameters -> LowLevelConfig."""
    return LowLevelConfig(
        kp_swing=tuple(get("kp_swing", [1000.0, 1000.0, 1000.0], "N/m, swing PD stiffness x y z")),
        kd_swing=tuple(get("kd_swing", [25.0, 25.0, 25.0], "N s/m, swing PD damping x y z")),
        kp_foot_rot=get("kp_foot_rot", 15.0, "N m/rad, swing foot pitch/yaw stiffness"),
        kd_foot_rot=get("kd_foot_rot", 0.5, "N m s/rad, swing foot pitch/yaw damping"),
        torque_limit=get("torque_limit", 33.5, "N m, output clamp"),
        safe_damping=get("safe_damping", 1.0, "N m s/rad, joint damping in safe mode"),
        max_plan_age=get("max_plan_age", 90, "ticks, plan age that trips the safe mode"),
        soft_speed_limit=get("soft_speed_limit", 15.0, "rad/s, joint speed above which it is braked"),
        speed_brake=get("speed_brake", 5.0, "N m s/rad, swing: damping on the speed above soft_speed_limit"),
        stance_speed_brake=get("stance_speed_brake", 10.0, "N m s/rad, the same brake on stance joints"),
        swing_feedforward=get("swing_feedforward", 1.0, "gain of the swing inverse-dynamics feedforward"),
        feedforward_damping=get("feedforward_damping", 0.05, "damping of the feedforward's pseudo-inverse"),
        swing=swing_config(get),
    )


def estimator_config(get: Getter) -> EstimatorConfig:
    """estimator_node parameters -> EstimatorConfig."""
    return EstimatorConfig(
        accel_noise=get("accel_noise", 0.5, "m/s^2, IMU acceleration noise std"),
        kin_pos_noise=get("kin_pos_noise", 0.003, "m, foot kinematics noise std"),
        kin_vel_noise=get("kin_vel_noise", 0.05, "m/s, stance foot velocity noise std"),
    )


def command_config(get: Getter):
    """mpc_node /cmd_vel conditioning parameters -> CommandConfig."""
    from biped_mpc.command import CommandConfig

    return CommandConfig(
        max_vx=get("max_vx", 2.0, "m/s"), max_vy=get("max_vy", 0.5, "m/s"),
        max_wz=get("max_wz", 1.5, "rad/s"),
        max_accel=tuple(get("max_accel", [1.5, 1.0, 3.0], "m/s^2, m/s^2, rad/s^2")),
        timeout=get("cmd_timeout", 1.0, "s of sim time before a silent /cmd_vel goes to zero"))
